/* k2_ampc_ff_selftest.h: the self-test of k2_ampc_ff on the integrator's target (k2gen 0.1.0); do not edit. */
#ifndef K2_AMPC_FF_SELFTEST_H
#define K2_AMPC_FF_SELFTEST_H

#ifdef __cplusplus
extern "C" {
#endif

/* what k2_ampc_ff_selftest_run returns: 0, or the first group that failed */
#define K2_AMPC_FF_SELFTEST_PASS 0
#define K2_AMPC_FF_SELFTEST_STEPS 1 /* steps */
#define K2_AMPC_FF_SELFTEST_RAMPS 2 /* ramps */
#define K2_AMPC_FF_SELFTEST_CALIBRATION_CHANGE 3 /* calibration change */
#define K2_AMPC_FF_SELFTEST_TORN_WRITE 4 /* torn write */
#define K2_AMPC_FF_SELFTEST_SPECIALS 5 /* IEEE specials */

/* Replay the recorded vectors through k2_ampc_ff_init and k2_ampc_ff_step and compare every
 * u and status bit for bit, and each group's hash of all outputs. No stdio, no heap: usable
 * bare-metal (build with -DK2_AMPC_FF_SELFTEST_NO_MAIN and call it from your own code).
 * Not reentrant: it uses one static instance. */
int k2_ampc_ff_selftest_run(void);

#ifdef __cplusplus
} /* extern "C" */
#endif

#endif /* K2_AMPC_FF_SELFTEST_H */
