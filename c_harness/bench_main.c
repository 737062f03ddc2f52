/* bench_main.c: drives one controller (generated or baseline) in closed loop for the bench.
 *
 * usage: bench N gen|base POLE GAIN U_DZ P_MAX
 * A first-order Hammerstein plant (pole, gain, dead zone from the command line) closes
 * the loop, with a deterministic noise sequence and a step reference profile, so both
 * implementations see the same kind of inputs. Callgrind counts only inside the step
 * function (--toggle-collect), so the plant costs nothing in the figure.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include BENCH_HEADER

#define CAT2(a, b) a##b
#define CAT(a, b) CAT2(a, b)
#define PFX(name) CAT(BENCH_PREFIX, name)

typedef PFX(_real) real;

#ifdef BENCH_WITH_BASELINE
void PFX(_baseline_step)(PFX(_state) *s, const PFX(_calib) *c, real p_meas, real p_ref,
                         PFX(_out) *out);
#endif

static double reference_bar(int k, double p_max_bar)
{
    static const double levels[4] = {0.25, 0.5, 0.75, 0.0};
    return levels[(k / 1000) % 4] * p_max_bar;
}

int main(int argc, char **argv)
{
    PFX(_state) state;
    PFX(_out) out;
    const PFX(_calib) *calib = &PFX(_calib_default);
    int n, k, use_baseline;
    double pole, gain, u_dz, p_max, p_bar = 0.0, checksum = 0.0;
    unsigned long lcg = 12345ul;

    if (argc != 7) {
        fprintf(stderr, "usage: %s N gen|base POLE GAIN U_DZ P_MAX\n", argv[0]);
        return 2;
    }
    n = atoi(argv[1]);
    use_baseline = (strcmp(argv[2], "base") == 0);
    pole = atof(argv[3]);
    gain = atof(argv[4]);
    u_dz = atof(argv[5]);
    p_max = atof(argv[6]);
    PFX(_init)(&state, calib);
    for (k = 0; k < n; ++k) {
        double noise, w;
        lcg = (lcg * 1664525ul + 1013904223ul) & 0xfffffffful;
        noise = 0.1 * ((double)(lcg >> 8) / 16777216.0 - 0.5);
        if (use_baseline) {
#ifdef BENCH_WITH_BASELINE
            PFX(_baseline_step)(&state, calib, (real)(p_bar + noise),
                                (real)reference_bar(k, p_max), &out);
#else
            fprintf(stderr, "no hand-written baseline of this controller\n");
            return 2;
#endif
        } else {
            PFX(_step)(&state, calib, (real)(p_bar + noise), (real)reference_bar(k, p_max), &out);
        }
        w = (double)out.u - u_dz;
        p_bar = pole * p_bar + gain * (w > 0.0 ? w : 0.0);
        checksum += (double)out.u;
    }
    printf("%.17g\n", checksum);
    return 0;
}
