/* osqp_driver.c: OSQP's generated code (embedded mode 2) over a recorded QP sequence.
 * Every instance updates P, A, q and u, then solves warm-started from the last solution.
 * bench_osqp_solve is what callgrind counts; the first moves go to stdout for the check. */
#include <stdio.h>

#include "osqp.h"
#include "bq_workspace.h"
#include "qp_sequence.h"

__attribute__((noinline)) void bench_osqp_solve(int k);

void bench_osqp_solve(int k)
{
    (void)osqp_update_data_mat(&bq_solver, seq_px[k], OSQP_NULL, SEQ_NP, seq_ax[k], OSQP_NULL,
                               SEQ_NA);
    (void)osqp_update_data_vec(&bq_solver, seq_q[k], OSQP_NULL, seq_u[k]);
    (void)osqp_solve(&bq_solver);
}

int main(void)
{
    int k;
    for (k = 0; k < SEQ_N; ++k) {
        bench_osqp_solve(k);
        printf("%.17g\n", (double)bq_solver.solution->x[0]);
    }
    return 0;
}
