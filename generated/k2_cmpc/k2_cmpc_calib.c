/* k2_cmpc_calib.c: the default calibration of k2_cmpc (k2gen 0.1.0, CasADi 3.8.2); do not edit.
 *
 * A translation unit of its own, so that no compiler can fold these values into the step:
 * the step reads them through memory, where a calibration tool changes them. Page switching:
 * link this object into the calibration (reference) flash page; the ECU overlays that page
 * with a RAM working page, and the A2L's CHARACTERISTICs and MEMORY_SEGMENT are at
 * k2_cmpc_calib_default. Do not build this file and k2_cmpc.c with link-time
 * optimisation across both (-flto), which could fold it again.
 */
#include "k2_cmpc.h"

const k2_cmpc_calib k2_cmpc_calib_default = {
    0.05, /* gamma */
    0.01, /* eps_norm */
    0.1, /* est_deadband_bar */
    0.03, /* pole_offset_max */
    0.5, /* gain_factor_min */
    2.0, /* gain_factor_max */
    389.9676, /* m0_r0_u_dz_ma */
    0.9939, /* m0_r0_pole */
    0.00041746, /* m0_r0_gain_bar_per_ma */
    337.0901, /* m1_r0_u_dz_ma */
    0.9717, /* m1_r0_pole */
    0.001225, /* m1_r0_gain_bar_per_ma */
    5.25, /* m1_r0_p_upper_bar */
    367.69, /* m1_r1_u_dz_ma */
    0.9711, /* m1_r1_pole */
    0.001635, /* m1_r1_gain_bar_per_ma */
    21.0, /* m1_r1_p_upper_bar */
    421.179, /* m1_r2_u_dz_ma */
    0.9513, /* m1_r2_pole */
    0.003533, /* m1_r2_gain_bar_per_ma */
    0.0, /* lag_pole_1 */
    0.7788007830714049, /* lag_pole_2 */
    0.8824969025845955, /* lag_pole_3 */
    2.0, /* blend_width_bar */
    0.9, /* select_memory */
    0.75, /* bank_nominal_others */
    0.3, /* switch_ratio */
    1.0, /* meas_gain */
    0.04, /* bias_gain */
    100000000.0, /* q_p */
    10000.0, /* r_dw */
    0.002, /* r_dw_gain_ref */
    0.7, /* ref_pole */
    80.0, /* ref_rate_max_per_s */
    3.0, /* fold_band_bar */
    10000000000.0, /* rho_slack */
    0.04, /* overshoot_frac */
    100.0, /* dw_max_ma */
    0.0, /* r_open_bar */
    -2.1, /* p_meas_min_bar */
    46.2, /* p_meas_max_bar */
    0.1, /* calib_hold_s */
    2000.0, /* safe_ramp_ma_per_s */
    0.2 /* restart_s */
};
