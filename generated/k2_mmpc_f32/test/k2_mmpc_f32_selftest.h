/* k2_mmpc_f32_selftest.h: the self-test of k2_mmpc_f32 on the integrator's target (k2gen 0.1.0); do not edit. */
#ifndef K2_MMPC_F32_SELFTEST_H
#define K2_MMPC_F32_SELFTEST_H

#ifdef __cplusplus
extern "C" {
#endif

/* what k2_mmpc_f32_selftest_run returns: 0, or the first group that failed */
#define K2_MMPC_F32_SELFTEST_PASS 0
#define K2_MMPC_F32_SELFTEST_STEPS 1 /* steps */
#define K2_MMPC_F32_SELFTEST_RAMPS 2 /* ramps */
#define K2_MMPC_F32_SELFTEST_CALIBRATION_CHANGE 3 /* calibration change */
#define K2_MMPC_F32_SELFTEST_TORN_WRITE 4 /* torn write */
#define K2_MMPC_F32_SELFTEST_SPECIALS 5 /* IEEE specials */

/* Replay the recorded vectors through k2_mmpc_f32_init and k2_mmpc_f32_step and compare every
 * u and status bit for bit, and each group's hash of all outputs. No stdio, no heap: usable
 * bare-metal (build with -DK2_MMPC_F32_SELFTEST_NO_MAIN and call it from your own code).
 * Not reentrant: it uses one static instance. */
int k2_mmpc_f32_selftest_run(void);

#ifdef __cplusplus
} /* extern "C" */
#endif

#endif /* K2_MMPC_F32_SELFTEST_H */
