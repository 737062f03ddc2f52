/* k2_ampc_ff_calib.c: the default calibration of k2_ampc_ff (k2gen 0.1.0, CasADi 3.8.2); do not edit.
 *
 * A translation unit of its own, so that no compiler can fold these values into the step:
 * the step reads them through memory, where a calibration tool changes them. Page switching:
 * link this object into the calibration (reference) flash page; the ECU overlays that page
 * with a RAM working page, and the A2L's CHARACTERISTICs and MEMORY_SEGMENT are at
 * k2_ampc_ff_calib_default. Do not build this file and k2_ampc_ff.c with link-time
 * optimisation across both (-flto), which could fold it again.
 */
#include "k2_ampc_ff.h"

const k2_ampc_ff_calib k2_ampc_ff_calib_default = {
    0.995, /* lambda_ff */
    0.5, /* cov_init */
    0.0001, /* cov_min */
    5.0, /* cov_max */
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
    1.0, /* bank_nominal_others */
    0.3, /* switch_ratio */
    1.0, /* meas_gain */
    0.04, /* bias_gain */
    0.75, /* ref_pole */
    0.002, /* ref_pole_gain_ref */
    2e-06, /* move_weight */
    0.0, /* r_open_bar */
    -2.1, /* p_meas_min_bar */
    46.2, /* p_meas_max_bar */
    0.1, /* calib_hold_s */
    2000.0, /* safe_ramp_ma_per_s */
    0.2 /* restart_s */
};
