/* batch_loop.h: what a campaign chunk in C (batch_loop.c) takes and returns. */
#ifndef K2_BATCH_LOOP_H
#define K2_BATCH_LOOP_H

#include <stdint.h>

/* one level of the run: the reference and the step segment the metrics judge */
typedef struct {
    int n_steps;
    const double *r_bar;
    int seg_start, seg_stop;
    double from_bar, to_bar;
    double opt_lo_bar, opt_hi_bar, reach_bar; /* 10 %, 90 % and the reach margin x level */
} k2l_level;

/* what the Python side needs of the run besides the levels */
typedef struct {
    double ts_s, p_max_bar;
    int ss_window;   /* samples of the steady-state error's mean */
    int p2p_window;  /* samples of the hold's peak-to-peak */
    int opt_steps;   /* samples of the time-optimal run */
} k2l_run;

typedef struct {
    double overshoot_pct, rise_ms, settle_ms, ess_pct_pmax;
    int hold_samples;
    double hold_p2p_bar, du_rms_ma, leak_recovery_ms;
    double u_max_seen_ma, p_max_seen_bar;
    double optimal_rise_ms, optimal_t90_ms;
    int reachable;
    int status_samples;  /* samples with any status bit */
    uint32_t status_bits; /* every bit seen */
} k2l_metrics;

#endif
