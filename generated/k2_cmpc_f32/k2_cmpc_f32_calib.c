/* k2_cmpc_f32_calib.c: the default calibration of k2_cmpc_f32 (k2gen 0.1.0, CasADi 3.8.2); do not edit.
 *
 * A translation unit of its own, so that no compiler can fold these values into the step:
 * the step reads them through memory, where a calibration tool changes them. Page switching:
 * link this object into the calibration (reference) flash page; the ECU overlays that page
 * with a RAM working page, and the A2L's CHARACTERISTICs and MEMORY_SEGMENT are at
 * k2_cmpc_f32_calib_default. Do not build this file and k2_cmpc_f32.c with link-time
 * optimisation across both (-flto), which could fold it again.
 */
#include "k2_cmpc_f32.h"

const k2_cmpc_f32_calib k2_cmpc_f32_calib_default = {
    5.0e-02f, /* gamma */
    1.0e-02f, /* eps_norm */
    1.0e-01f, /* est_deadband_bar */
    3.0e-02f, /* pole_offset_max */
    5.0e-01f, /* gain_factor_min */
    2.0e+00f, /* gain_factor_max */
    3.899676e+02f, /* m0_r0_u_dz_ma */
    9.939e-01f, /* m0_r0_pole */
    4.1746e-04f, /* m0_r0_gain_bar_per_ma */
    3.370901e+02f, /* m1_r0_u_dz_ma */
    9.717e-01f, /* m1_r0_pole */
    1.225e-03f, /* m1_r0_gain_bar_per_ma */
    5.25e+00f, /* m1_r0_p_upper_bar */
    3.6769e+02f, /* m1_r1_u_dz_ma */
    9.711e-01f, /* m1_r1_pole */
    1.635e-03f, /* m1_r1_gain_bar_per_ma */
    2.1e+01f, /* m1_r1_p_upper_bar */
    4.21179e+02f, /* m1_r2_u_dz_ma */
    9.513e-01f, /* m1_r2_pole */
    3.533e-03f, /* m1_r2_gain_bar_per_ma */
    0.0e+00f, /* lag_pole_1 */
    7.788008e-01f, /* lag_pole_2 */
    8.824969e-01f, /* lag_pole_3 */
    2.0e+00f, /* blend_width_bar */
    9.0e-01f, /* select_memory */
    7.5e-01f, /* bank_nominal_others */
    3.0e-01f, /* switch_ratio */
    1.0e+00f, /* meas_gain */
    4.0e-02f, /* bias_gain */
    1.0e+08f, /* q_p */
    1.0e+04f, /* r_dw */
    2.0e-03f, /* r_dw_gain_ref */
    7.0e-01f, /* ref_pole */
    8.0e+01f, /* ref_rate_max_per_s */
    3.0e+00f, /* fold_band_bar */
    1.0e+10f, /* rho_slack */
    4.0e-02f, /* overshoot_frac */
    1.0e+02f, /* dw_max_ma */
    0.0e+00f, /* r_open_bar */
    -2.1e+00f, /* p_meas_min_bar */
    4.62e+01f, /* p_meas_max_bar */
    1.0e-01f, /* calib_hold_s */
    2.0e+03f, /* safe_ramp_ma_per_s */
    2.0e-01f /* restart_s */
};
