/* k2_ampc_baseline.c: the k2_ampc law written by hand, the bench's baseline.
 *
 * Same equations and the same guards as the generated controller (calibration range
 * check, measurement and reference guards, the valve bank of base models x delays x
 * lags, the estimator's correction, the output bias, the prediction through the delay
 * and the one move over the coincidence horizon), written the way an engineer would for
 * an ECU: small loops over the hypotheses, inline clamps (no libm call), a branch where
 * work can be skipped (no learning inside the dead band, no prediction step beyond the
 * delay in use). It uses the generated header's types and state layout so that one
 * driver calls both.
 * Build with -DK2B_PREFIX=k2_ampc -DK2B_PREFIX_UPPER=K2_AMPC -DK2B_HEADER='"k2_ampc.h"'
 * (add -DK2B_F32 for the float32 twin); the estimator is the normalized gradient, or
 * -DK2B_EST_UG (unnormalized gradient), -DK2B_EST_KF (Kalman filter), -DK2B_EST_FF
 * (forgetting factor) for the siblings k2_ampc_ug, _kf, _ff.
 */
#include <math.h>
#include <string.h>

#include K2B_HEADER

#define K2B_CAT2(a, b) a##b
#define K2B_CAT(a, b) K2B_CAT2(a, b)
#define K2B(name) K2B_CAT(K2B_PREFIX, name)

typedef K2B(_real) real;

#ifdef K2B_F32
#define K2B_SQRT sqrtf
#else
#define K2B_SQRT sqrt
#endif

#if defined(K2B_EST_KF) || defined(K2B_EST_FF)
#define K2B_COVARIANCE 1
#endif

#define K2B_UP(name) K2B_CAT(K2B_PREFIX_UPPER, name)
#define U_MAX K2B_UP(_U_MAX_MA)
#define P_MAX K2B_UP(_P_MAX_BAR)

#define N_BASES 2
#define N_DELAYS 4
#define N_LAGS 3
#define N_HYP (N_BASES * N_DELAYS * N_LAGS)
#define HORIZON 3
/* state layout of the generated header */
#define X_PAST K2B_UP(_X_U_PAST_1)
#define X_CUR K2B_UP(_X_I_D0_L1)
#define X_ERR K2B_UP(_X_J_M0_D0_L1)
#define CORRELATION_LIMIT ((real)0.99)

typedef struct {
    real pole, gain, dz;
} local_t;

static real clampr(real x, real lo, real hi)
{
    return (x < lo) ? lo : ((x > hi) ? hi : x);
}

static real max0(real x)
{
    return (x > (real)0) ? x : (real)0;
}

static int in01(real x)
{
    return x > (real)0 && x < (real)1;
}

/* the estimator's own fields (cov_init is used by init only, which projects it) */
static int estimator_calib_ok(const K2B(_calib) *c)
{
#if defined(K2B_EST_KF)
    return (c->r1_pole >= (real)0 && c->r1_pole <= (real)1) &&
           (c->r1_gain >= (real)0 && c->r1_gain <= (real)1) &&
           (c->r2 > (real)0 && c->r2 <= (real)1e6) &&
           (c->cov_min > (real)0 && c->cov_min <= (real)1e6) &&
           (c->cov_max > (real)0 && c->cov_max <= (real)1e6) && (c->cov_min < c->cov_max);
#elif defined(K2B_EST_FF)
    return (c->lambda_ff >= (real)0.9 && c->lambda_ff <= (real)1) &&
           (c->cov_min > (real)0 && c->cov_min <= (real)1e6) &&
           (c->cov_max > (real)0 && c->cov_max <= (real)1e6) && (c->cov_min < c->cov_max);
#elif defined(K2B_EST_UG)
    return c->gamma > (real)0 && c->gamma <= (real)1;
#else
    return (c->gamma > (real)0 && c->gamma <= (real)1) &&
           (c->eps_norm > (real)0 && c->eps_norm <= (real)1);
#endif
}

/* the estimator's correction (pole, normalized gain) from the regressor and the error in
 * full-scale units; the covariance estimators update cov[3] = (p11, p12, p22) */
static void estimate(const K2B(_calib) *c, real psi_p, real psi_w, real e_n, real *cov,
                     real *d_pole, real *d_gain_n)
{
#if defined(K2B_COVARIANCE)
    const real v1 = cov[0] * psi_p + cov[1] * psi_w;
    const real v2 = cov[1] * psi_p + cov[2] * psi_w;
#if defined(K2B_EST_KF)
    const real scale = c->r2 + psi_p * v1 + psi_w * v2;
    real p11 = cov[0] - v1 * v1 / scale + c->r1_pole;
    real p12 = cov[1] - v1 * v2 / scale;
    real p22 = cov[2] - v2 * v2 / scale + c->r1_gain;
#else
    const real scale = c->lambda_ff + psi_p * v1 + psi_w * v2;
    real p11 = (cov[0] - v1 * v1 / scale) / c->lambda_ff;
    real p12 = (cov[1] - v1 * v2 / scale) / c->lambda_ff;
    real p22 = (cov[2] - v2 * v2 / scale) / c->lambda_ff;
#endif
    real limit;
    *d_pole = v1 / scale * e_n;
    *d_gain_n = v2 / scale * e_n;
    /* bounded: the diagonal in [cov_min, cov_max], the correlation below its limit */
    p11 = clampr(p11, c->cov_min, c->cov_max);
    p22 = clampr(p22, c->cov_min, c->cov_max);
    limit = CORRELATION_LIMIT * K2B_SQRT(p11 * p22);
    cov[0] = p11;
    cov[1] = clampr(p12, -limit, limit);
    cov[2] = p22;
#elif defined(K2B_EST_UG)
    const real step = c->gamma * e_n;
    (void)cov;
    *d_pole = step * psi_p;
    *d_gain_n = step * psi_w;
#else
    const real k = c->gamma * e_n / (psi_p * psi_p + psi_w * psi_w + c->eps_norm);
    (void)cov;
    *d_pole = k * psi_p;
    *d_gain_n = k * psi_w;
#endif
}

static int calib_ok(const K2B(_calib) *c)
{
    /* the same intervals and relations as the generated range check */
    return estimator_calib_ok(c) &&
           (c->est_deadband_bar >= (real)0 && c->est_deadband_bar <= P_MAX) &&
           (c->pole_offset_max >= (real)0 && c->pole_offset_max <= (real)0.5) &&
           (c->gain_factor_min > (real)0 && c->gain_factor_min <= (real)1) &&
           (c->gain_factor_max >= (real)1 && c->gain_factor_max <= (real)10) &&
           (c->m0_r0_u_dz_ma >= (real)0 && c->m0_r0_u_dz_ma < U_MAX) && in01(c->m0_r0_pole) &&
           (c->m0_r0_gain_bar_per_ma > (real)0 && c->m0_r0_gain_bar_per_ma <= (real)1) &&
           (c->m1_r0_u_dz_ma >= (real)0 && c->m1_r0_u_dz_ma < U_MAX) && in01(c->m1_r0_pole) &&
           (c->m1_r0_gain_bar_per_ma > (real)0 && c->m1_r0_gain_bar_per_ma <= (real)1) &&
           (c->m1_r0_p_upper_bar > (real)0 && c->m1_r0_p_upper_bar <= P_MAX) &&
           (c->m1_r1_u_dz_ma >= (real)0 && c->m1_r1_u_dz_ma < U_MAX) && in01(c->m1_r1_pole) &&
           (c->m1_r1_gain_bar_per_ma > (real)0 && c->m1_r1_gain_bar_per_ma <= (real)1) &&
           (c->m1_r1_p_upper_bar > (real)0 && c->m1_r1_p_upper_bar <= P_MAX) &&
           (c->m1_r2_u_dz_ma >= (real)0 && c->m1_r2_u_dz_ma < U_MAX) && in01(c->m1_r2_pole) &&
           (c->m1_r2_gain_bar_per_ma > (real)0 && c->m1_r2_gain_bar_per_ma <= (real)1) &&
           (c->lag_pole_1 >= (real)0 && c->lag_pole_1 < (real)1) &&
           (c->lag_pole_2 >= (real)0 && c->lag_pole_2 < (real)1) &&
           (c->lag_pole_3 >= (real)0 && c->lag_pole_3 < (real)1) &&
           (c->blend_width_bar > (real)0 && c->blend_width_bar <= P_MAX) &&
           (c->select_memory >= (real)0 && c->select_memory < (real)1) &&
           (c->switch_ratio > (real)0 && c->switch_ratio <= (real)1) &&
           (c->bias_gain >= (real)0 && c->bias_gain <= (real)1) &&
           (c->ref_pole >= (real)0 && c->ref_pole < (real)1) &&
           (c->ref_pole_gain_ref >= (real)0 && c->ref_pole_gain_ref <= (real)1) &&
           (c->move_weight >= (real)0 && c->move_weight <= (real)1) &&
           (c->r_open_bar >= (real)0 && c->r_open_bar <= (real)0.1 * P_MAX) &&
           (c->p_meas_min_bar >= -P_MAX && c->p_meas_min_bar <= (real)0) &&
           (c->p_meas_max_bar >= (real)0.5 * P_MAX && c->p_meas_max_bar <= (real)2 * P_MAX) &&
           (c->calib_hold_s >= (real)0 && c->calib_hold_s <= (real)10) &&
           (c->safe_ramp_ma_per_s > (real)0 && c->safe_ramp_ma_per_s <= (real)1000 * U_MAX) &&
           (c->restart_s >= (real)0 && c->restart_s <= (real)10) &&
           (c->gain_factor_min < c->gain_factor_max) &&
           (c->m1_r0_p_upper_bar < c->m1_r1_p_upper_bar);
}

/* base b at pressure p: the regions blended over the blend width (inv_blend is its
 * inverse, computed once a sample), the correction applied */
static local_t local_at(const K2B(_calib) *c, int b, real p, real inv_blend, real offset,
                        real factor)
{
    local_t l;
    if (b == 0) {
        l.pole = c->m0_r0_pole;
        l.gain = c->m0_r0_gain_bar_per_ma;
        l.dz = c->m0_r0_u_dz_ma;
    } else {
        const real s1 = clampr((p - c->m1_r0_p_upper_bar) * inv_blend + (real)0.5, (real)0,
                               (real)1);
        const real s2 = clampr((p - c->m1_r1_p_upper_bar) * inv_blend + (real)0.5, (real)0,
                               (real)1);
        l.pole = c->m1_r0_pole + s1 * (c->m1_r1_pole - c->m1_r0_pole) +
                 s2 * (c->m1_r2_pole - c->m1_r1_pole);
        l.gain = c->m1_r0_gain_bar_per_ma +
                 s1 * (c->m1_r1_gain_bar_per_ma - c->m1_r0_gain_bar_per_ma) +
                 s2 * (c->m1_r2_gain_bar_per_ma - c->m1_r1_gain_bar_per_ma);
        l.dz = c->m1_r0_u_dz_ma + s1 * (c->m1_r1_u_dz_ma - c->m1_r0_u_dz_ma) +
               s2 * (c->m1_r2_u_dz_ma - c->m1_r1_u_dz_ma);
    }
    l.pole += offset;
    l.gain *= factor;
    return l;
}

static real model_step(const local_t *l, real p, real i, real bias)
{
    return l->pole * p + l->gain * max0(i - l->dz) + bias;
}

/* the law on the calibration c; cal_ok 0 closes the valve and learns nothing */
static void law_step(K2B(_state) *s, const K2B(_calib) *c, int cal_ok, real p_meas,
                     real p_ref, K2B(_out) *out)
{
    real *x = s->x;
    real offset = x[0], factor = x[1], bias = x[3];
    const real p_prev = x[2];
    const int prev_valid = (x[5] != (real)0);
    const int used = (int)x[6];
    const int meas_ok = (p_meas >= c->p_meas_min_bar) && (p_meas <= c->p_meas_max_bar);
    const real lag[N_LAGS] = {c->lag_pole_1, c->lag_pole_2, c->lag_pole_3};
    const real inv_blend = (real)1 / c->blend_width_bar;
#ifdef K2B_COVARIANCE
    real *cov = &x[K2B_UP(_X_COV_11)];
#else
    real *cov = (real *)0; /* the gradient estimators have no covariance */
#endif
    real *past = &x[X_PAST];
    real *cur = &x[X_CUR];
    real *err = &x[X_ERR];
    real predicted[N_HYP];
    local_t prev[N_BASES];
    local_t judged[N_BASES];
    uint32_t status = 0u;
    real r, p, e_used, u, best_err;
    int h, d, l, b, best, sel;

    if (p_ref >= (real)0 && p_ref <= P_MAX) {
        r = p_ref;
    } else {
        status |= 2u;
        r = (p_ref > P_MAX) ? P_MAX : ((p_ref < (real)0) ? (real)0 : x[4]);
    }
    /* the current that acted over the last sample, per delay and lag */
    for (d = 0; d < N_DELAYS; d++) {
        for (l = 0; l < N_LAGS; l++) {
            real *i = &cur[d * N_LAGS + l];
            *i = lag[l] * *i + ((real)1 - lag[l]) * past[d];
        }
    }
    for (b = 0; b < N_BASES; b++) {
        prev[b] = local_at(c, b, p_prev, inv_blend, offset, factor);
        judged[b] = prev[b];
        if (b != used / (N_DELAYS * N_LAGS)) {
            /* the correction was learnt on the base in use: another base is judged part
             * of the way back to its identified model */
            const local_t nominal = local_at(c, b, p_prev, inv_blend, (real)0, (real)1);
            judged[b].pole += c->bank_nominal_others * (nominal.pole - prev[b].pole);
            judged[b].gain += c->bank_nominal_others * (nominal.gain - prev[b].gain);
        }
    }
    for (h = 0; h < N_HYP; h++) {
        b = h / (N_DELAYS * N_LAGS);
        predicted[h] = model_step(&judged[b], p_prev, cur[h % (N_DELAYS * N_LAGS)], bias);
    }
    if (meas_ok) {
        p = p_meas;
    } else {
        status |= 1u;
        p = predicted[used];
    }
    if (meas_ok && prev_valid) {
        for (h = 0; h < N_HYP; h++) {
            const real e = p - predicted[h];
            err[h] = c->select_memory * err[h] + e * e;
        }
    }
    best = 0;
    best_err = err[0];
    for (h = 1; h < N_HYP; h++) {
        if (err[h] < best_err) {
            best = h;
            best_err = err[h];
        }
    }
    sel = (best_err + (real)1e-4 < c->switch_ratio * (err[used] + (real)1e-4)) ? best : used;

    /* correction and bias, learnt on the hypothesis in use for this sample */
    e_used = p - predicted[used];
    if (cal_ok && meas_ok && prev_valid) {
        if ((e_used < (real)0 ? -e_used : e_used) > c->est_deadband_bar) {
            const local_t *lu = &prev[used / (N_DELAYS * N_LAGS)];
            const real w = max0(cur[used % (N_DELAYS * N_LAGS)] - lu->dz);
            real d_pole, d_gain_n;
            estimate(c, p_prev / P_MAX, w / U_MAX, e_used / P_MAX, cov, &d_pole, &d_gain_n);
            offset = clampr(offset + d_pole, -c->pole_offset_max, c->pole_offset_max);
            factor = clampr(factor * ((real)1 + d_gain_n * (P_MAX / U_MAX) / lu->gain),
                            c->gain_factor_min, c->gain_factor_max);
        }
        bias += c->bias_gain * e_used;
    }
    if (sel / (N_DELAYS * N_LAGS) != used / (N_DELAYS * N_LAGS)) {
        /* a correction learnt on one base means nothing on another */
        offset = (real)0;
        factor = (real)1;
    }

    /* the hypothesis now in use, through its delay, then the coincidence move */
    {
        const int bs = sel / (N_DELAYS * N_LAGS);
        const int ds = (sel / N_LAGS) % N_DELAYS;
        const real lp = lag[sel % N_LAGS];
        real pp = p, ii = cur[sel % (N_DELAYS * N_LAGS)];
        real free_p, free_i, forced_p = (real)0, forced_i = (real)0, target, u_free;
        real share = (real)1, traj;
        local_t ln;
        int j;
        for (j = 0; j < ds; j++) {
            ii = lp * ii + ((real)1 - lp) * past[ds - j - 1];
            ln = local_at(c, bs, pp, inv_blend, offset, factor);
            pp = model_step(&ln, pp, ii, bias);
        }
        ln = local_at(c, bs, pp, inv_blend, offset, factor);
        free_p = pp;
        free_i = ii;
        for (j = 0; j < HORIZON; j++) {
            free_i = lp * free_i;
            forced_i = lp * forced_i + ((real)1 - lp);
            free_p = ln.pole * free_p + ln.gain * (free_i - ln.dz) + bias;
            forced_p = ln.pole * forced_p + ln.gain * forced_i;
        }
        /* below ref_pole_gain_ref the trajectory closes the error more slowly */
        if (c->ref_pole_gain_ref > (real)0 && ln.gain < c->ref_pole_gain_ref) {
            share = ln.gain / c->ref_pole_gain_ref;
        }
        traj = (real)1 - ((real)1 - c->ref_pole) * share;
        target = r - traj * traj * traj * (r - pp);
        u_free = (forced_p * (target - free_p) + c->move_weight * past[0]) /
                 (forced_p * forced_p + c->move_weight);
        u = clampr(u_free, (real)0, U_MAX);
        if (!cal_ok || r <= c->r_open_bar) {
            u = (real)0;
        }
        out->p_pred = pp;
    }
    if (!cal_ok) {
        status |= 4u;
    }
    for (d = N_DELAYS - 1; d > 0; d--) {
        past[d] = past[d - 1];
    }
    past[0] = u;
    x[0] = offset;
    x[1] = factor;
    x[2] = p;
    x[3] = bias;
    x[4] = r;
    x[5] = meas_ok ? (real)1 : (real)0;
    x[6] = (real)sel;
    out->u = u;
    out->status = status;
    out->pole_offset = offset;
    out->gain_factor = factor;
    out->bias_bar = bias;
    out->p_used = p;
    out->hypothesis = (real)sel;
    out->pred_error = (meas_ok && prev_valid) ? e_used : (real)0;
}

/* ---- the C contract around the law, as an engineer writes it for a vehicle ---- */
#define SEEN 1u
#define LIMIT 2u
#define TS K2B_UP(_TS_S)

/* a slot of the state's calibration holds the struct's fields end to end (every field is
 * a real: the struct has no padding), so the struct is copied in whole and read back */
typedef char slot_holds_the_struct[(sizeof(K2B(_calib)) == sizeof(((K2B(_state) *)0)->calib[0]))
                                   ? 1 : -1];

static const K2B(_calib) *slot_calib(const K2B(_state) *s, uint32_t k)
{
    return (const K2B(_calib) *)(const void *)s->calib[k];
}

/* the state init gives: no correction, no bias, the most cautious hypothesis, at rest */
static void reset_state(K2B(_state) *s, const K2B(_calib) *c)
{
    int k;
    for (k = 0; k < K2B_UP(_NX); k++) {
        s->x[k] = (real)0;
    }
    s->x[1] = (real)1;
    s->x[6] = (real)(N_HYP - 1);
#ifdef K2B_COVARIANCE
    s->x[K2B_UP(_X_COV_11)] = clampr(c->cov_init, c->cov_min, c->cov_max);
    s->x[K2B_UP(_X_COV_22)] = s->x[K2B_UP(_X_COV_11)];
#else
    (void)c;
#endif
}

static int state_ok(const K2B(_state) *s)
{
    const real *x = s->x;
    real sum = (real)0;
    int k;
    for (k = 0; k < K2B_UP(_NX); k++) {
        sum += x[k]; /* NaN or infinite when an entry is */
    }
    return sum - sum == (real)0 && s->u_sent >= (real)0 && s->u_sent <= U_MAX &&
           x[1] >= (real)0 && x[5] >= (real)0 && x[5] <= (real)1 && x[6] >= (real)0 &&
#ifdef K2B_COVARIANCE
           x[K2B_UP(_X_COV_11)] >= (real)0 && x[K2B_UP(_X_COV_22)] >= (real)0 &&
#endif
           x[6] <= (real)(N_HYP - 1);
}

void K2B(_baseline_step)(K2B(_state) *s, const K2B(_calib) *c, real p_meas, real p_ref,
                         K2B(_out) *out)
{
    const uint32_t fresh = 1u - (s->slot & 1u);
    const K2B(_calib) *use;
    uint32_t status = 0u;
    int whole, react = 0;
    real u_law, u, step_ma;

    /* every field read once; the last valid one is kept */
    (void)memcpy(s->calib[fresh], c, sizeof(*c));
    whole = calib_ok(slot_calib(s, fresh));
    if (whole) {
        s->slot = fresh;
        s->flags |= SEEN;
        s->calib_invalid_n = 0u;
    } else {
        status |= 4u;
        if (s->calib_invalid_n < 0xFFFFFFFFu) {
            s->calib_invalid_n++;
        }
    }
    use = slot_calib(s, (s->flags & SEEN) ? (s->slot & 1u) : fresh);
    if (!state_ok(s)) {
        reset_state(s, use);
        if (!(s->u_sent >= (real)0 && s->u_sent <= U_MAX)) {
            s->u_sent = (real)0;
        }
        s->flags |= LIMIT;
        s->limit_n = (uint32_t)(use->restart_s / TS);
        status |= 16u;
    }
    law_step(s, use, (s->flags & SEEN) != 0u, p_meas, p_ref, out);
    u_law = u = out->u;
    step_ma = use->safe_ramp_ma_per_s * TS;
    if (!whole && (s->flags & SEEN)) {
        react = (real)s->calib_invalid_n * TS > use->calib_hold_s;
    }
    if (react) {
        u = (s->u_sent - step_ma > (real)0) ? s->u_sent - step_ma : (real)0;
        s->flags |= LIMIT;
        status |= 8u;
    } else if (s->flags & LIMIT) {
        if (s->u_sent > (real)0) {
            u = clampr(u_law, s->u_sent - step_ma, s->u_sent + step_ma);
        }
        if (s->limit_n > 0u) {
            s->limit_n--;
        } else if (u == u_law) {
            s->flags &= ~LIMIT;
        }
    }
    if (u != u_law) {
        s->x[X_PAST] = u;
    }
    out->u = u;
    s->u_sent = u;
    out->status |= status;
}
