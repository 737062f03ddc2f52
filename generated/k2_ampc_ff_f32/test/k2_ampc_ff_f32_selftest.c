/* k2_ampc_ff_f32_selftest.c: replays the recorded vectors of k2_ampc_ff_f32 on the integrator's target (k2gen 0.1.0); do not edit.
 *
 * Build and run (prints PASS and exits 0, or prints the first mismatch and exits 1):
 *   cc -std=c99 -O2 -ffp-contract=off -fno-fast-math -fno-math-errno -Wall -Wextra -Wpedantic -Werror -I<dir>
 *   <dir>/k2_ampc_ff_f32.c <dir>/k2_ampc_ff_f32_calib.c <dir>/test/k2_ampc_ff_f32_selftest.c -lm
 * Bare-metal: build with -DK2_AMPC_FF_F32_SELFTEST_NO_MAIN and call k2_ampc_ff_f32_selftest_run()
 * (no stdio, no heap), which returns 0 or the first group that failed:
 *   1 K2_AMPC_FF_F32_SELFTEST_STEPS: steps
 *   2 K2_AMPC_FF_F32_SELFTEST_RAMPS: ramps
 *   3 K2_AMPC_FF_F32_SELFTEST_CALIBRATION_CHANGE: calibration change
 *   4 K2_AMPC_FF_F32_SELFTEST_TORN_WRITE: torn write
 *   5 K2_AMPC_FF_F32_SELFTEST_SPECIALS: IEEE specials
 * On an IEEE-754 target with subnormals, NaN and Inf every group passes, big-endian too; a
 * flush-to-zero core (TriCore, e200 SPE) may fail only group 5. A build with -ffast-math
 * fails: it changes the arithmetic the vectors recorded.
 */
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "k2_ampc_ff_f32.h"
#include "k2_ampc_ff_f32_selftest.h"
#include "k2_ampc_ff_f32_vectors.h"

/* what differed first */
#define K2_AMPC_FF_F32_ST_U 1u
#define K2_AMPC_FF_F32_ST_STATUS 2u
#define K2_AMPC_FF_F32_ST_HASH 3u

typedef struct {
    uint32_t group;     /* 1-based, 0: none */
    uint32_t sample;    /* index into the vectors */
    uint32_t what;      /* K2_AMPC_FF_F32_ST_* */
    uint32_t got;
    uint32_t expected;
} k2_ampc_ff_f32_st_mismatch;

/* static, so that a small bare-metal stack need not hold an instance */
static k2_ampc_ff_f32_state k2_ampc_ff_f32_st_state;
static k2_ampc_ff_f32_calib k2_ampc_ff_f32_st_calib;
static k2_ampc_ff_f32_out k2_ampc_ff_f32_st_out;

static uint32_t k2_ampc_ff_f32_st_bits(k2_ampc_ff_f32_real x)
{
    uint32_t b;
    (void)memcpy(&b, &x, sizeof b);
    return b;
}

static k2_ampc_ff_f32_real k2_ampc_ff_f32_st_real(uint32_t b)
{
    k2_ampc_ff_f32_real x;
    (void)memcpy(&x, &b, sizeof x);
    return x;
}

/* FNV-1a over the value's bytes, least significant first: the same on any byte order */
static uint32_t k2_ampc_ff_f32_st_hash(uint32_t h, uint32_t bits, uint32_t n_bytes)
{
    uint32_t i;
    for (i = 0u; i < n_bytes; ++i) {
        h = (h ^ (uint32_t)(bits & 0xFFu)) * 16777619u;
        bits >>= 8;
    }
    return h;
}

/* an output's bits, any NaN as one pattern (a NaN's sign and payload are open), tested on
 * the bits so that no compiler option can fold the test away */
static uint32_t k2_ampc_ff_f32_st_hash_real(uint32_t h, k2_ampc_ff_f32_real x)
{
    uint32_t b = k2_ampc_ff_f32_st_bits(x);
    if (((b & 0x7F800000) == 0x7F800000) && ((b & 0x007FFFFF) != 0u)) {
        b = 0x7FC00000;
    }
    return k2_ampc_ff_f32_st_hash(h, b, 4u);
}

static int k2_ampc_ff_f32_st_group(uint32_t g, k2_ampc_ff_f32_st_mismatch *m)
{
    uint32_t h = 2166136261u;
    uint32_t k, w;
    k2_ampc_ff_f32_st_calib = k2_ampc_ff_f32_calib_default;
    k2_ampc_ff_f32_init(&k2_ampc_ff_f32_st_state, &k2_ampc_ff_f32_st_calib);
    for (k = k2_ampc_ff_f32_vec_group_start[g]; k < k2_ampc_ff_f32_vec_group_start[g + 1u]; ++k) {
        uint32_t u;
        for (w = 0u; w < K2_AMPC_FF_F32_VEC_WRITES; ++w) {
            if (k2_ampc_ff_f32_vec_writes[w].sample == k) {
                k2_ampc_ff_f32_real value = k2_ampc_ff_f32_st_real(k2_ampc_ff_f32_vec_writes[w].bits);
                /* one whole field, as a calibration tool writes it */
                (void)memcpy((unsigned char *)&k2_ampc_ff_f32_st_calib + k2_ampc_ff_f32_vec_writes[w].offset,
                             &value, sizeof value);
            }
        }
        k2_ampc_ff_f32_step(&k2_ampc_ff_f32_st_state, &k2_ampc_ff_f32_st_calib,
                            k2_ampc_ff_f32_st_real(k2_ampc_ff_f32_vec_p_meas[k]), k2_ampc_ff_f32_st_real(k2_ampc_ff_f32_vec_p_ref[k]),
                            &k2_ampc_ff_f32_st_out);
        u = k2_ampc_ff_f32_st_bits(k2_ampc_ff_f32_st_out.u);
        m->group = g + 1u;
        m->sample = k;
        if (u != k2_ampc_ff_f32_vec_u[k]) {
            m->what = K2_AMPC_FF_F32_ST_U;
            m->got = u;
            m->expected = k2_ampc_ff_f32_vec_u[k];
            return 1;
        }
        if (k2_ampc_ff_f32_st_out.status != k2_ampc_ff_f32_vec_status[k]) {
            m->what = K2_AMPC_FF_F32_ST_STATUS;
            m->got = k2_ampc_ff_f32_st_out.status;
            m->expected = k2_ampc_ff_f32_vec_status[k];
            return 1;
        }
        h = k2_ampc_ff_f32_st_hash_real(h, k2_ampc_ff_f32_st_out.u);
        h = k2_ampc_ff_f32_st_hash(h, k2_ampc_ff_f32_st_out.status, 4u);
        h = k2_ampc_ff_f32_st_hash_real(h, k2_ampc_ff_f32_st_out.pole_offset);
        h = k2_ampc_ff_f32_st_hash_real(h, k2_ampc_ff_f32_st_out.gain_factor);
        h = k2_ampc_ff_f32_st_hash_real(h, k2_ampc_ff_f32_st_out.bias_bar);
        h = k2_ampc_ff_f32_st_hash_real(h, k2_ampc_ff_f32_st_out.p_used);
        h = k2_ampc_ff_f32_st_hash_real(h, k2_ampc_ff_f32_st_out.hypothesis);
        h = k2_ampc_ff_f32_st_hash_real(h, k2_ampc_ff_f32_st_out.pred_error);
        h = k2_ampc_ff_f32_st_hash_real(h, k2_ampc_ff_f32_st_out.p_pred);
    }
    if (h != k2_ampc_ff_f32_vec_group_hash[g]) {
        m->what = K2_AMPC_FF_F32_ST_HASH;
        m->got = h;
        m->expected = k2_ampc_ff_f32_vec_group_hash[g];
        return 1;
    }
    return 0;
}

/* 0 when every group passes, else the first group that failed (and what differed) */
static int k2_ampc_ff_f32_st_first_failure(k2_ampc_ff_f32_st_mismatch *m)
{
    uint32_t g;
    m->group = 0u;
    m->sample = 0u;
    m->what = 0u;
    m->got = 0u;
    m->expected = 0u;
    for (g = 0u; g < K2_AMPC_FF_F32_VEC_GROUPS; ++g) {
        if (k2_ampc_ff_f32_st_group(g, m) != 0) {
            return (int)(g + 1u);
        }
    }
    m->group = 0u;
    return 0;
}

int k2_ampc_ff_f32_selftest_run(void)
{
    k2_ampc_ff_f32_st_mismatch m;
    return k2_ampc_ff_f32_st_first_failure(&m);
}

#ifndef K2_AMPC_FF_F32_SELFTEST_NO_MAIN
#include <stdio.h>

static const char *const k2_ampc_ff_f32_st_group_name[K2_AMPC_FF_F32_VEC_GROUPS] = {
    "steps", "ramps", "calibration change", "torn write", "IEEE specials"
};

static void k2_ampc_ff_f32_st_print_bits(const char *label, uint32_t bits)
{
    (void)printf(" %s 0x%08lX", label, (unsigned long)bits);
}

int main(void)
{
    static const char *const what[4] = {"", "u", "status", "hash of all outputs"};
    k2_ampc_ff_f32_st_mismatch m;
    int failed = k2_ampc_ff_f32_st_first_failure(&m);
    if (failed == 0) {
        (void)printf("k2_ampc_ff_f32 self-test: PASS (%lu samples in %lu groups)\n",
                     (unsigned long)K2_AMPC_FF_F32_VEC_N, (unsigned long)K2_AMPC_FF_F32_VEC_GROUPS);
        return 0;
    }
    (void)printf("k2_ampc_ff_f32 self-test: FAIL in group %d (%s), sample %lu: %s", failed,
                 k2_ampc_ff_f32_st_group_name[m.group - 1u], (unsigned long)m.sample, what[m.what]);
    k2_ampc_ff_f32_st_print_bits("got", m.got);
    k2_ampc_ff_f32_st_print_bits("expected", m.expected);
    (void)printf("\n");
    return 1;
}
#endif
