/* selftest_main.c: runs a controller's generated self-test (test/<prefix>_selftest.c, built
 * with -D<PREFIX>_SELFTEST_NO_MAIN) on the emulated Cortex-M, as an integrator runs it on
 * their target: no stdio, the result printed through semihosting as selftest=<group>
 * (0: every group passed) and returned as the exit status.
 *
 * Build with -DSELFTEST_RUN=k2_ampc_selftest_run. */
#include "pil_io.h"

int SELFTEST_RUN(void);

int main(void)
{
    static char text[] = "selftest=0\n";
    int failed = SELFTEST_RUN();
    text[9] = (char)('0' + ((failed >= 0 && failed <= 9) ? failed : 9));
    pil_print(text);
    return failed;
}
