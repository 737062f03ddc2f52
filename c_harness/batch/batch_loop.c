/* batch_loop.c: a campaign chunk in one call -- controller, plant and metrics in C.
 *
 * Compiled with the generated <prefix>.c, batch_step.c and batch_plant.c (BATCH_PREFIX,
 * BATCH_HEADER set by the build). For every instance: the time-optimal figures of its plant
 * (U_max from rest, without the sensor: k2gen.campaign.verdict.time_optimal) once, then
 * for every level the closed loop of the generated <prefix>_step and the C plant over the
 * whole run, and the metrics of k2gen.sil.metrics on the run's traces (step_metrics,
 * hold_metrics, leak_recovery_ms), with numpy's semantics: NaN propagates through max and
 * min, and means are numpy's pairwise sums, so the figures are those of sil/metrics.
 * An instance's results depend on its own plant and calibration alone.
 */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include BATCH_HEADER
#include "batch_plant.h"
#include "batch_loop.h"

#define CAT2(a, b) a##b
#define CAT(a, b) CAT2(a, b)
#define PFX(name) CAT(BATCH_PREFIX, name)

#define K2L_SETTLING_BAND 0.05 /* k2gen.sil.metrics.SETTLING_BAND */

static double np_max(double a, double b)
{
    if (isnan(a) || isnan(b)) {
        return a + b;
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

/* numpy's pairwise summation of a contiguous float64 array (add.reduce), bit for bit */
static double pairwise_sum(const double *a, int n)
{
    if (n < 8) {
        double res = 0.0;
        int i;
        for (i = 0; i < n; ++i) {
            res += a[i];
        }
        return res;
    }
    if (n <= 128) {
        double r[8], res;
        int i, j;
        for (j = 0; j < 8; ++j) {
            r[j] = a[j];
        }
        for (i = 8; i < n - (n % 8); i += 8) {
            for (j = 0; j < 8; ++j) {
                r[j] += a[i + j];
            }
        }
        res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        for (; i < n; ++i) {
            res += a[i];
        }
        return res;
    }
    {
        int n2 = n / 2;
        n2 -= n2 % 8;
        return pairwise_sum(a, n2) + pairwise_sum(a + n2, n - n2);
    }
}

static int kept(int k, int64_t ex_lo, int64_t ex_hi)
{
    return (ex_lo < 0) || (k < ex_lo) || (k >= ex_hi);
}

/* sil.metrics.step_metrics, hold_metrics and leak_recovery_ms of one run; scratch: n_steps */
static void run_metrics(const k2l_run *run, const k2l_level *lv, const double *p,
                        const double *u, int64_t ex_lo, int64_t ex_hi, double *scratch,
                        k2l_metrics *m)
{
    int start = lv->seg_start, stop = lv->seg_stop, len = stop - start;
    double size = lv->to_bar - lv->from_bar, band = K2L_SETTLING_BAND * fabs(size);
    double top = NAN, ms = run->ts_s * 1e3;
    int i, i10 = -1, i90 = -1, last_out = -1, n_kept = 0, first, n_win, count;
    for (i = 0; i < len; ++i) {
        double y = p[start + i];
        double progress = (size != 0.0) ? (y - lv->from_bar) / size : 0.0;
        top = (i == 0) ? progress : np_max(top, progress);
        if ((i10 < 0) && (progress >= 0.1)) {
            i10 = i;
        }
        if ((i90 < 0) && (progress >= 0.9)) {
            i90 = i;
        }
        if (kept(start + i, ex_lo, ex_hi)) {
            if (fabs(y - lv->to_bar) > band) {
                last_out = i;
            }
            scratch[n_kept++] = y;
        }
    }
    top = top - 1.0;
    m->overshoot_pct = ((top > 0.0) ? top : 0.0) * 100.0;
    m->rise_ms = ((i90 >= 0) && (i10 >= 0)) ? (double)(i90 - i10) * run->ts_s * 1e3 : NAN;
    if (last_out < 0) {
        m->settle_ms = 0.0;
    } else if (last_out == len - 1) {
        m->settle_ms = NAN;
    } else {
        m->settle_ms = (double)(last_out + 1) * run->ts_s * 1e3;
    }
    n_win = (n_kept < run->ss_window) ? n_kept : run->ss_window;
    m->ess_pct_pmax = fabs(lv->to_bar - pairwise_sum(scratch + (n_kept - n_win), n_win)
                           / (double)n_win) / run->p_max_bar * 100.0;
    /* the hold: from settling (or the second half) to the end, without the exclusion */
    first = isfinite(m->settle_ms) ? (int)rint(m->settle_ms / ms) : len / 2;
    first = start + ((first > 1) ? first : 1);
    {
        double hi = NAN, lo = NAN;
        int n_hold = 0, n_p2p = 0, prev = -2, p2p_from = stop - run->p2p_window;
        count = 0;
        for (i = first; i < stop; ++i) {
            if (!kept(i, ex_lo, ex_hi)) {
                continue;
            }
            ++n_hold;
            if (i >= p2p_from) {
                hi = (n_p2p == 0) ? p[i] : np_max(hi, p[i]);
                lo = (n_p2p == 0) ? p[i] : np_min(lo, p[i]);
                ++n_p2p;
            }
            if (prev == i - 1) {
                double du = u[i] - u[i - 1];
                scratch[count++] = du * du;
            }
            prev = i;
        }
        if (n_hold == 0) {
            m->hold_samples = 0;
            m->hold_p2p_bar = NAN;
            m->du_rms_ma = NAN;
        } else {
            m->hold_p2p_bar = (n_p2p > 0) ? hi - lo : NAN;
            m->hold_samples = count;
            m->du_rms_ma = (count > 0) ? sqrt(pairwise_sum(scratch, count) / (double)count)
                                       : NAN;
        }
    }
    /* the recovery from a leak change inside the step */
    m->leak_recovery_ms = NAN;
    if ((ex_lo >= 0) && (start <= ex_lo) && (ex_lo < stop)
        && !(fabs(p[ex_lo] - lv->to_bar) > band)) {
        int end = (ex_hi < stop) ? (int)ex_hi : stop;
        last_out = -1;
        for (i = (int)ex_lo; i < end; ++i) {
            if (fabs(p[i] - lv->to_bar) > band) {
                last_out = i - (int)ex_lo;
            }
        }
        m->leak_recovery_ms = (last_out >= 0) ? (double)(last_out + 1) * run->ts_s * 1e3 : 0.0;
    }
}

/* verdict.time_optimal of one plant at every level: U_max from rest, the true pressure */
static void time_optimal(const k2p_params *par, const k2l_run *run, int n_levels,
                         const k2l_level *levels, double *queue, double *drift,
                         k2l_metrics *out, int stride)
{
    k2p_params quiet = *par;
    k2p_state st;
    int k, j;
    quiet.sigma_bar = 0.0;
    quiet.quant_bar = 0.0;
    k2p_reset(&quiet, &st, queue);
    st.drift = drift; /* filled here, for the closed-loop runs of the same plant */
    st.drift_len = (int64_t)run->opt_steps;
    for (j = 0; j < n_levels; ++j) {
        out[j * stride].optimal_rise_ms = -1.0; /* i10 while searching */
        out[j * stride].optimal_t90_ms = -1.0;  /* i90 */
    }
    for (k = 0; k <= run->opt_steps; ++k) {
        if (k > 0) {
            k2p_step(&quiet, &st, quiet.u_max_ma);
        }
        for (j = 0; j < n_levels; ++j) {
            k2l_metrics *m = &out[j * stride];
            if ((m->optimal_rise_ms < 0.0) && (st.p_bar >= levels[j].opt_lo_bar)) {
                m->optimal_rise_ms = (double)k;
            }
            if ((m->optimal_t90_ms < 0.0) && (st.p_bar >= levels[j].opt_hi_bar)) {
                m->optimal_t90_ms = (double)k;
            }
        }
    }
    for (j = 0; j < n_levels; ++j) {
        k2l_metrics *m = &out[j * stride];
        if (m->optimal_t90_ms >= 0.0) {
            int64_t i10 = (int64_t)m->optimal_rise_ms, i90 = (int64_t)m->optimal_t90_ms;
            m->optimal_rise_ms = (double)(i90 - i10) * run->ts_s * 1e3;
            m->optimal_t90_ms = (double)i90 * run->ts_s * 1e3;
        } else {
            m->optimal_rise_ms = INFINITY;
            m->optimal_t90_ms = INFINITY;
        }
        m->reachable = st.p_bar >= levels[j].reach_bar;
    }
}

/* every instance at every level: out[j * n + i]; traces (if not NULL) p[(j n + i) T + k];
 * scratch: 3 max(n_steps, opt_steps + 1) + 2 K2P_MAX_REGIONS opt_steps doubles */
void PFX(_chunk)(int n, const k2p_params *par, const PFX(_calib) *calibs,
                 const k2l_run *run, int n_levels, const k2l_level *levels,
                 const int64_t *ex_lo, const int64_t *ex_hi, double *queue, double *scratch,
                 k2l_metrics *out, double *p_trace, double *u_trace)
{
    int i, j, k;
    int n_steps = levels[0].n_steps;
    int span = (n_steps > run->opt_steps + 1) ? n_steps : run->opt_steps + 1;
    double *p_run = scratch, *u_run = scratch + n_steps, *work = scratch + 2 * n_steps;
    double *drift = scratch + 3 * span;
    for (i = 0; i < n; ++i) {
        time_optimal(&par[i], run, n_levels, levels, queue, drift, &out[i], n);
        for (j = 0; j < n_levels; ++j) {
            const k2l_level *lv = &levels[j];
            k2l_metrics *m = &out[j * n + i];
            PFX(_state) cs;
            PFX(_out) o;
            k2p_state st;
            double u_max = -INFINITY, p_max = -INFINITY;
            int finite = 1;
            size_t row = ((size_t)j * (size_t)n + (size_t)i) * (size_t)n_steps;
            double *p = (p_trace != NULL) ? p_trace + row : p_run;
            double *u = (u_trace != NULL) ? u_trace + row : u_run;
            m->status_samples = 0;
            m->status_bits = 0U;
            k2p_reset(&par[i], &st, queue);
            st.drift = drift;
            st.drift_len = (int64_t)run->opt_steps;
            st.drift_ready = 1;
            PFX(_init)(&cs, &calibs[i]);
            for (k = 0; k < n_steps; ++k) {
                double meas;
                p[k] = st.p_bar;
                meas = k2p_measure(&par[i], &st);
                PFX(_step)(&cs, &calibs[i], (PFX(_real))meas, (PFX(_real))lv->r_bar[k], &o);
                u[k] = (double)o.u;
                if (o.status != 0U) {
                    m->status_samples += 1;
                    m->status_bits |= (uint32_t)o.status;
                }
                k2p_step(&par[i], &st, u[k]);
                u_max = (k == 0) ? u[k] : np_max(u_max, u[k]);
                p_max = (k == 0) ? p[k] : np_max(p_max, p[k]);
                finite = finite && isfinite(p[k]);
            }
            run_metrics(run, lv, p, u, ex_lo[i], ex_hi[i], work, m);
            m->u_max_seen_ma = u_max;
            m->p_max_seen_bar = finite ? p_max : NAN;
        }
    }
}
