/* batch_plant.h: B Hammerstein plants with the perturbations of docs/requirements.md §7 and
 * the hydraulics of §8, stepped in C; the twin of k2gen/actuator/batch_plant.py.
 *
 * Every constant that needs exp, log or pow (poles, gains, line matrices, filter pole) is
 * computed once in Python by the numpy batch plant and handed over here, so both plants
 * start from the same bits; only the drift within a run and the blend across regions call
 * exp or pow at run time. The measurement noise is counter-based (k2p_normal): draw d of
 * a plant is a function of its seed and d alone, with no libm call (a series logarithm and
 * sqrt, which IEEE 754 rounds exactly), so numpy (k2gen/actuator/noise.py) draws the same
 * bits and a plant's noise does not depend on which chunk or batch it runs in.
 */
#ifndef K2_BATCH_PLANT_H
#define K2_BATCH_PLANT_H

#include <stdint.h>

#define K2P_MAX_REGIONS 8
/* attempts of the polar method per pair of draws; all 64 rejected (probability 1e-43): 0 */
#define K2P_ATTEMPTS 64

typedef struct {
    int n_regions;
    double upper[K2P_MAX_REGIONS];     /* upper bound of each region, bar (last: +inf) */
    double pole[K2P_MAX_REGIONS];      /* at the start of the run (drift factors applied) */
    double gain[K2P_MAX_REGIONS];
    double dz[K2P_MAX_REGIONS];
    double dump_pole[K2P_MAX_REGIONS]; /* pole ** (1 / dump_ratio) of each region */
    double tau0[K2P_MAX_REGIONS];      /* the model's time constants, s (drift) */
    double steady0[K2P_MAX_REGIONS];   /* the model's steady gains, bar/mA (drift) */
    double dz0[K2P_MAX_REGIONS];       /* the model's dead zones, mA (drift) */
    double ts_s, u_max_ma;
    int delay;                          /* model's + perturbation's, samples */
    double model_lag_pole, lag_pole, half_band_ma;
    int drifting;
    double tcf, gf, dzf, drift_tau, drift_gain;
    double blend_bar;
    double sigma_bar, quant_bar;
    double fill_ma_s, dump_ratio;
    int flow_on;
    double dp_max_bar;
    int line_on;
    double line_a[4], line_b[2];
    double filter_pole;
    int64_t leak_k;                     /* first sample with the dropped gain; -1: none */
    double leak_keep;
    uint64_t seed;
} k2p_params;

typedef struct {
    double p_bar, p_valve_bar, dp_line, p_sensor_bar, fill_left_ma_s;
    double i_model, i_lagged, i_valve;
    double spare;                       /* the second draw of the last pair */
    int64_t k;                          /* steps taken */
    uint64_t draws;                     /* measurements taken */
    double *queue;                      /* delay + 1 commands, the caller's memory */
    /* optional (NULL: none): the drifting poles and gains of steps 0 .. drift_len - 1,
     * 2 * K2P_MAX_REGIONS doubles a step, filled by the first run that takes those steps
     * (drift_ready 0) and read by the runs after it (1), so that a plant's runs call exp
     * once per step and region instead of once per run; the same expressions, the same bits */
    double *drift;
    int64_t drift_len;
    int drift_ready;
} k2p_state;

/* draw d of the stream `seed`: a standard normal, bit-identical to k2gen.actuator.noise */
double k2p_normal(uint64_t seed, uint64_t d);
void k2p_normals(uint64_t seed, uint64_t first, int n, double *out);

void k2p_reset(const k2p_params *par, k2p_state *st, double *queue);
double k2p_measure(const k2p_params *par, k2p_state *st);
void k2p_step(const k2p_params *par, k2p_state *st, double u_ma);

/* B plants per call: queue holds sum(delay_i + 1) doubles, in instance order */
void k2p_batch_reset(int n, const k2p_params *par, k2p_state *st, double *queue);
void k2p_batch_measure(int n, const k2p_params *par, k2p_state *st, double *p_meas);
void k2p_batch_step(int n, const k2p_params *par, k2p_state *st, const double *u_ma);

#endif
