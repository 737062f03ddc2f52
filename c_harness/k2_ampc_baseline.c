/* k2_ampc_baseline.c: the k2_ampc law written by hand, the bench's baseline.
 *
 * Same equations and the same guards as the generated controller (calibration range
 * check, measurement and reference guards, projected normalized-gradient estimator,
 * one-step MPC with integral action, dead-zone inverse), written the way an engineer
 * would for an ECU. It uses the generated header's types so that one bench driver
 * calls both. Build with -DK2B_PREFIX=k2_ampc -DK2B_PREFIX_UPPER=K2_AMPC
 * -DK2B_HEADER='"k2_ampc.h"' (add -DK2B_F32 for the float32 twin).
 */
#include <math.h>
#include K2B_HEADER

#define K2B_CAT2(a, b) a##b
#define K2B_CAT(a, b) K2B_CAT2(a, b)
#define K2B(name) K2B_CAT(K2B_PREFIX, name)

typedef K2B(_real) real;

#ifdef K2B_F32
#define FMIN fminf
#define FMAX fmaxf
#define FABS fabsf
#else
#define FMIN fmin
#define FMAX fmax
#define FABS fabs
#endif

#define K2B_UP(name) K2B_CAT(K2B_PREFIX_UPPER, name)
#define U_MAX K2B_UP(_U_MAX_MA)
#define P_MAX K2B_UP(_P_MAX_BAR)
#define TS K2B_UP(_TS_S)

static real clampr(real x, real lo, real hi)
{
    return FMIN(FMAX(x, lo), hi);
}

static int calib_ok(const K2B(_calib) *c)
{
    /* the same intervals and relations as the generated range check (the initial
     * estimates are used by init only, which projects them into the box) */
    return (c->u_dz_ma >= (real)0 && c->u_dz_ma < U_MAX) &&
           (c->gamma > (real)0 && c->gamma <= (real)1) &&
           (c->eps_norm > (real)0 && c->eps_norm <= (real)1) &&
           (c->est_deadband_bar >= (real)0 && c->est_deadband_bar <= P_MAX) &&
           (c->pole_min > (real)0 && c->pole_min < (real)1) &&
           (c->pole_max > (real)0 && c->pole_max < (real)1) &&
           (c->gain_min_bar_per_ma > (real)0 && c->gain_min_bar_per_ma <= (real)1) &&
           (c->gain_max_bar_per_ma > (real)0 && c->gain_max_bar_per_ma <= (real)1) &&
           (c->q_p > (real)0 && c->q_p <= (real)1e12) &&
           (c->r_w >= (real)0 && c->r_w <= (real)1e12) &&
           (c->q_int >= (real)0 && c->q_int <= (real)1e16) &&
           (c->q_int_max_bar_s > (real)0 && c->q_int_max_bar_s <= (real)1e3) &&
           (c->r_open_bar >= (real)0 && c->r_open_bar <= (real)0.1 * P_MAX) &&
           (c->p_meas_min_bar >= -P_MAX && c->p_meas_min_bar <= (real)0) &&
           (c->p_meas_max_bar >= (real)0.5 * P_MAX && c->p_meas_max_bar <= (real)2 * P_MAX) &&
           (c->pole_min < c->pole_max) && (c->gain_min_bar_per_ma < c->gain_max_bar_per_ma);
}

void K2B(_baseline_step)(K2B(_state) *s, const K2B(_calib) *c, real p_meas, real p_ref,
                         K2B(_out) *out)
{
    real *x = s->x;
    real pole = x[0], gain = x[1], p_prev = x[2], w_prev = x[3], q = x[4];
    const int prev_valid = (x[6] != (real)0);
    const int cal_ok = calib_ok(c);
    const int meas_ok = (p_meas >= c->p_meas_min_bar) && (p_meas <= c->p_meas_max_bar);
    uint32_t status = 0u;
    int learn;
    real r, p, psi_p, psi_w, gain_n, err_n, step, q_cand, qp_eff, w_free, w = (real)0;
    real w_max, u = (real)0;

    if (p_ref >= (real)0 && p_ref <= P_MAX) {
        r = p_ref;
    } else {
        status |= 2u;
        r = (p_ref > P_MAX) ? P_MAX : ((p_ref < (real)0) ? (real)0 : x[5]);
    }
    if (meas_ok) {
        p = p_meas;
    } else {
        status |= 1u;
        p = pole * p_prev + gain * w_prev;
    }

    /* normalized gradient in full-scale units, projection, dead band */
    psi_p = p_prev / P_MAX;
    psi_w = w_prev / U_MAX;
    gain_n = gain * (U_MAX / P_MAX);
    err_n = p / P_MAX - (pole * psi_p + gain_n * psi_w);
    if (cal_ok) {
        learn = meas_ok && prev_valid && (FABS(err_n) * P_MAX > c->est_deadband_bar);
        if (learn) {
            step = c->gamma * err_n / (psi_p * psi_p + psi_w * psi_w + c->eps_norm);
            pole = clampr(pole + step * psi_p, c->pole_min, c->pole_max);
            gain = clampr(gain + step * psi_w * (P_MAX / U_MAX), c->gain_min_bar_per_ma,
                          c->gain_max_bar_per_ma);
        }
        /* integral with conditional integration, one-step MPC move */
        q_cand = clampr(meas_ok ? q + TS * (r - p) : q, -c->q_int_max_bar_s,
                        c->q_int_max_bar_s);
        qp_eff = c->q_p + c->q_int * (TS * TS);
        w_free = gain * (qp_eff * (r - pole * p) + c->q_int * TS * q_cand) /
                 (gain * gain * qp_eff + c->r_w);
        w_max = U_MAX - c->u_dz_ma;
        w = clampr(w_free, (real)0, w_max);
        if (r <= c->r_open_bar) {
            /* clutch open: valve closed, integral cleared */
            w = (real)0;
            q = (real)0;
        } else if (w_free >= (real)0 && w_free <= w_max) {
            q = q_cand;
        }
        u = (w > (real)0) ? FMIN(w + c->u_dz_ma, U_MAX) : (real)0;
    } else {
        /* valve closed, estimates and integral frozen */
        status |= 4u;
    }

    x[0] = pole;
    x[1] = gain;
    x[2] = p;
    x[3] = w;
    x[4] = q;
    x[5] = r;
    x[6] = meas_ok ? (real)1 : (real)0;
    out->u = u;
    out->status = status;
    out->w = w;
    out->pole_hat = pole;
    out->gain_hat = gain;
    out->integral = q;
    out->p_used = p;
    out->pred_error = (meas_ok && prev_valid) ? err_n * P_MAX : (real)0;
}
