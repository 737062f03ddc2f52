/* daqp_driver.c: DAQP (dual active set) over the same recorded QP sequence, each instance
 * solved from its data (DAQP has no warm start across changing matrices).
 * bench_daqp_solve is what callgrind counts. */
#include <stdio.h>
#include <string.h>

#include "api.h"
#include "qp_sequence.h"

static double x_out[SEQ_NV];

__attribute__((noinline)) void bench_daqp_solve(int k);

void bench_daqp_solve(int k)
{
    DAQPProblem qp;
    DAQPResult res;
    memset(&qp, 0, sizeof(qp));
    static double lower[SEQ_M];
    static int sense[SEQ_M];
    int i;
    for (i = 0; i < SEQ_M; ++i) {
        lower[i] = -1e30;
        sense[i] = 0;
    }
    qp.n = SEQ_NV;
    qp.m = SEQ_M;
    qp.ms = 0;
    qp.H = (double *)seq_hd[k];
    qp.f = (double *)seq_q[k];
    qp.A = (double *)seq_ad[k];
    qp.bupper = (double *)seq_u[k];
    qp.blower = lower;
    qp.sense = sense;
    qp.break_points = NULL;
    qp.nh = 0;
    qp.problem_type = 0;
    memset(&res, 0, sizeof(res));
    res.x = x_out;
    res.lam = NULL;
    daqp_quadprog(&res, &qp, NULL);
}

int main(void)
{
    int k;
    for (k = 0; k < SEQ_N; ++k) {
        bench_daqp_solve(k);
        printf("%.17g\n", x_out[0]);
    }
    return 0;
}
