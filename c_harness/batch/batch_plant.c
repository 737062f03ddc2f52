/* batch_plant.c: the C twin of k2gen/actuator/batch_plant.py (see batch_plant.h).
 *
 * The arithmetic is the numpy plant's, operation for operation and in the same order, so
 * that the open-loop test can hold the two to each other: max and min propagate NaN as
 * numpy's maximum and minimum do, and rounding to the quantization step is half to even
 * (numpy's round). Build with -ffp-contract=off (no fused multiply-add).
 */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include "batch_plant.h"

#define K2P_KISS_P_BAR 0.3 /* k2gen.actuator.hydraulics.KISS_P_BAR */
#define K2P_DRIFT_S 1.5    /* k2gen.actuator.plant.DRIFT_S */
#define K2P_GOLDEN 0x9e3779b97f4a7c15ULL
#define K2P_LN2 0.6931471805599453
#define K2P_SQRT_HALF 0.7071067811865476

static double np_max(double a, double b)
{
    if (isnan(a) || isnan(b)) {
        return a + b; /* NaN, as numpy.maximum */
    }
    return (a >= b) ? a : b;
}

static double np_min(double a, double b)
{
    if (isnan(a) || isnan(b)) {
        return a + b;
    }
    return (a <= b) ? a : b;
}

/* splitmix64's finaliser: a bijection of 64-bit words with full avalanche */
static uint64_t mix64(uint64_t z)
{
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
}

/* a uniform in [-1, 1) with 53 bits, from counter c of the stream keyed `key` (exact) */
static double uniform_pm1(uint64_t key, uint64_t c)
{
    uint64_t h = mix64(key + c * K2P_GOLDEN);
    return (double)(h >> 11) * 0x1p-53 * 2.0 - 1.0;
}

/* ln(s) for 0 < s < 1 by frexp (exact) and the atanh series, 11 terms (error ~1e-17) */
static double series_log(double s)
{
    int e;
    double m = frexp(s, &e);
    double t, z, poly;
    if (m < K2P_SQRT_HALF) {
        m *= 2.0;
        e -= 1;
    }
    t = (m - 1.0) / (m + 1.0);
    z = t * t;
    poly = 1.0 / 23.0;
    poly = poly * z + 1.0 / 21.0;
    poly = poly * z + 1.0 / 19.0;
    poly = poly * z + 1.0 / 17.0;
    poly = poly * z + 1.0 / 15.0;
    poly = poly * z + 1.0 / 13.0;
    poly = poly * z + 1.0 / 11.0;
    poly = poly * z + 1.0 / 9.0;
    poly = poly * z + 1.0 / 7.0;
    poly = poly * z + 1.0 / 5.0;
    poly = poly * z + 1.0 / 3.0;
    return (double)e * K2P_LN2 + (2.0 * t + 2.0 * t * z * poly);
}

/* pair m of the stream: Marsaglia's polar method, attempt j from counters 2(m A + j), +1 */
static void normal_pair(uint64_t seed, uint64_t m, double *first, double *second)
{
    uint64_t key = mix64(seed + K2P_GOLDEN);
    uint64_t j;
    *first = 0.0;
    *second = 0.0;
    for (j = 0U; j < (uint64_t)K2P_ATTEMPTS; ++j) {
        uint64_t c = (m * (uint64_t)K2P_ATTEMPTS + j) * 2U;
        double x1 = uniform_pm1(key, c);
        double x2 = uniform_pm1(key, c + 1U);
        double s = x1 * x1 + x2 * x2;
        if ((s < 1.0) && (s > 0.0)) {
            double f = sqrt(-2.0 * series_log(s) / s);
            *first = x1 * f;
            *second = x2 * f;
            return;
        }
    }
}

double k2p_normal(uint64_t seed, uint64_t d)
{
    double a, b;
    normal_pair(seed, d >> 1, &a, &b);
    return ((d & 1U) != 0U) ? b : a;
}

void k2p_normals(uint64_t seed, uint64_t first, int n, double *out)
{
    int i;
    for (i = 0; i < n; ++i) {
        out[i] = k2p_normal(seed, first + (uint64_t)i);
    }
}

void k2p_reset(const k2p_params *par, k2p_state *st, double *queue)
{
    int i;
    st->p_bar = 0.0;
    st->p_valve_bar = 0.0;
    st->dp_line = 0.0;
    st->p_sensor_bar = 0.0;
    st->fill_left_ma_s = par->fill_ma_s;
    st->i_model = 0.0;
    st->i_lagged = 0.0;
    st->i_valve = 0.0;
    st->spare = 0.0;
    st->k = 0;
    st->draws = 0U;
    st->queue = queue;
    st->drift = NULL;
    st->drift_len = 0;
    st->drift_ready = 0;
    for (i = 0; i <= par->delay; ++i) {
        queue[i] = 0.0;
    }
}

double k2p_measure(const k2p_params *par, k2p_state *st)
{
    double p = (par->filter_pole != 0.0) ? st->p_sensor_bar : st->p_bar;
    uint64_t d = st->draws;
    st->draws = d + 1U;
    if (par->sigma_bar != 0.0) {
        double n;
        if ((d & 1U) == 0U) {
            normal_pair(par->seed, d >> 1, &n, &st->spare);
        } else {
            n = st->spare;
        }
        p = p + par->sigma_bar * n;
    }
    if (par->quant_bar != 0.0) {
        p = par->quant_bar * rint(p / par->quant_bar);
    }
    return p;
}

/* pole, gain and dead zone at the valve's pressure (numpy: BatchPlant._pole_gain_dz) */
static void pole_gain_dz(const k2p_params *par, const k2p_state *st, double *pole,
                         double *gain, double *dz, double *dump_pole)
{
    double pl[K2P_MAX_REGIONS] = {0.0}, gn[K2P_MAX_REGIONS] = {0.0}, z[K2P_MAX_REGIONS] = {0.0};
    const double *a_pole = par->pole, *a_gain = par->gain, *a_dz = par->dz;
    double p = st->p_valve_bar;
    int r, n = par->n_regions;
    int computed = 0; /* the dump pole needs pow when the pole is not a table entry */
    if (par->drifting) {
        int tabled = (st->drift != NULL) && (st->k < st->drift_len);
        double *row = tabled ? st->drift + st->k * 2 * K2P_MAX_REGIONS : NULL;
        for (r = 0; r < n; ++r) {
            z[r] = par->dz0[r] * par->dzf;
        }
        if (tabled && st->drift_ready) {
            a_pole = row;
            a_gain = row + K2P_MAX_REGIONS;
        } else {
            double frac = (double)st->k * par->ts_s;
            double tcf, gf;
            frac = ((K2P_DRIFT_S < frac) ? K2P_DRIFT_S : frac) / K2P_DRIFT_S;
            tcf = par->tcf * (1.0 + par->drift_tau * frac);
            gf = par->gf * (1.0 + par->drift_gain * frac);
            for (r = 0; r < n; ++r) {
                /* a padded region repeats its neighbour: the same exp, computed once */
                pl[r] = ((r > 0) && (par->tau0[r] == par->tau0[r - 1]))
                            ? pl[r - 1] : exp(-par->ts_s / (par->tau0[r] * tcf));
                gn[r] = par->steady0[r] * gf * (1.0 - pl[r]);
            }
            a_pole = pl;
            a_gain = gn;
            if (tabled) {
                for (r = 0; r < n; ++r) {
                    row[r] = pl[r];
                    row[K2P_MAX_REGIONS + r] = gn[r];
                }
            }
        }
        a_dz = z;
        computed = 1;
    }
    if (par->blend_bar != 0.0) {
        double vp = a_pole[0], vg = a_gain[0], vz = a_dz[0];
        for (r = 0; r < n - 1; ++r) {
            double share = (p - par->upper[r]) / par->blend_bar + 0.5;
            share = np_min(np_max(share, 0.0), 1.0);
            vp += share * (a_pole[r + 1] - a_pole[r]);
            vg += share * (a_gain[r + 1] - a_gain[r]);
            vz += share * (a_dz[r + 1] - a_dz[r]);
        }
        *pole = vp;
        *gain = vg;
        *dz = vz;
        computed = 1;
        r = 0;
    } else {
        int index = 0; /* numpy's argmax: the first region above p, else the first */
        for (r = 0; r < n; ++r) {
            if (p < par->upper[r]) {
                index = r;
                break;
            }
        }
        r = index;
        *pole = a_pole[r];
        *gain = a_gain[r];
        *dz = a_dz[r];
    }
    if (par->dump_ratio != 1.0) {
        *dump_pole = computed ? pow(*pole, 1.0 / par->dump_ratio) : par->dump_pole[r];
    } else {
        *dump_pole = *pole;
    }
}

void k2p_step(const k2p_params *par, k2p_state *st, double u_ma)
{
    double u = np_min(np_max(u_ma, 0.0), par->u_max_ma);
    double pole, gain, dz, dump_pole, w, p_v, p_next;
    int ring = par->delay + 1;
    st->queue[st->k % ring] = u;
    u = st->queue[(st->k + 1) % ring]; /* (k - delay) mod (delay + 1) */
    if (par->model_lag_pole != 0.0) {
        st->i_model = par->model_lag_pole * st->i_model + (1.0 - par->model_lag_pole) * u;
        u = st->i_model;
    } else {
        st->i_model = u;
    }
    st->i_lagged = par->lag_pole * st->i_lagged + (1.0 - par->lag_pole) * u;
    st->i_valve = np_min(np_max(st->i_valve, st->i_lagged - par->half_band_ma),
                         st->i_lagged + par->half_band_ma);
    pole_gain_dz(par, st, &pole, &gain, &dz, &dump_pole);
    if ((st->k >= par->leak_k) && (par->leak_k >= 0)) {
        gain = gain * par->leak_keep;
    }
    w = np_max(0.0, st->i_valve - dz);
    p_v = st->p_valve_bar;
    if ((par->dump_ratio != 1.0) && (gain * w < (1.0 - pole) * p_v)) {
        gain = gain * (1.0 - dump_pole) / (1.0 - pole);
        pole = dump_pole;
    }
    p_next = pole * p_v + gain * w;
    if (par->flow_on) {
        p_next = np_min(np_max(p_next, p_v - par->dp_max_bar), p_v + par->dp_max_bar);
    }
    if (st->fill_left_ma_s > 0.0) {
        st->fill_left_ma_s = st->fill_left_ma_s - w * par->ts_s;
        if (st->fill_left_ma_s > 0.0) {
            p_next = np_min(p_next, K2P_KISS_P_BAR);
        }
    }
    st->p_valve_bar = p_next;
    if (par->line_on) {
        const double *a = par->line_a;
        double p = st->p_bar, dp = st->dp_line;
        st->p_bar = a[0] * p + a[1] * dp + par->line_b[0] * p_next;
        st->dp_line = a[2] * p + a[3] * dp + par->line_b[1] * p_next;
    } else {
        st->p_bar = p_next;
        st->dp_line = 0.0;
    }
    if (par->filter_pole != 0.0) {
        st->p_sensor_bar = par->filter_pole * st->p_sensor_bar
                           + (1.0 - par->filter_pole) * st->p_bar;
    } else {
        st->p_sensor_bar = 0.0;
    }
    st->k += 1;
}

void k2p_batch_reset(int n, const k2p_params *par, k2p_state *st, double *queue)
{
    int i;
    for (i = 0; i < n; ++i) {
        k2p_reset(&par[i], &st[i], queue);
        queue += par[i].delay + 1;
    }
}

void k2p_batch_measure(int n, const k2p_params *par, k2p_state *st, double *p_meas)
{
    int i;
    for (i = 0; i < n; ++i) {
        p_meas[i] = k2p_measure(&par[i], &st[i]);
    }
}

void k2p_batch_step(int n, const k2p_params *par, k2p_state *st, const double *u_ma)
{
    int i;
    for (i = 0; i < n; ++i) {
        k2p_step(&par[i], &st[i], u_ma[i]);
    }
}
