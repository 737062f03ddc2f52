/* daqp_warm_driver.c: DAQP as a controller would run it, over the same recorded QP sequence.
 * The workspace is set up once, from the first instance (not counted); every instance then
 * updates the matrices and vectors in it (daqp_update_ldp: H's factor, the constraint
 * matrix, the linear term, the bounds) and solves warm-started from the working set the
 * previous solve ended on (daqp_solve keeps it). bench_daqp_warm_solve is what callgrind
 * counts, one dump per call; the first move and the iterations go to stdout. */
#include <stdio.h>
#include <string.h>

#include "api.h"
#include "utils.h"
#include "qp_sequence.h"

static double lower[SEQ_M];
static int sense[SEQ_M];
static DAQPProblem qp;
static DAQPWorkspace work;
static DAQPResult res;
static double x_out[SEQ_NV];
static double lam_out[SEQ_M];

__attribute__((noinline)) void bench_daqp_warm_solve(int k);

void bench_daqp_warm_solve(int k)
{
    qp.H = (double *)seq_hd[k];
    qp.f = (double *)seq_q[k];
    qp.A = (double *)seq_ad[k];
    qp.bupper = (double *)seq_u[k];
    (void)daqp_update_ldp(DAQP_UPDATE_Rinv + DAQP_UPDATE_M + DAQP_UPDATE_v + DAQP_UPDATE_d,
                          &work, &qp);
    daqp_solve(&res, &work);
}

int main(void)
{
    int i, k;
    double setup_time = 0.0;
    for (i = 0; i < SEQ_M; ++i) {
        lower[i] = -1e30;
        sense[i] = 0;
    }
    memset(&qp, 0, sizeof(qp));
    memset(&work, 0, sizeof(work));
    qp.n = SEQ_NV;
    qp.m = SEQ_M;
    qp.ms = 0;
    qp.H = (double *)seq_hd[0];
    qp.f = (double *)seq_q[0];
    qp.A = (double *)seq_ad[0];
    qp.bupper = (double *)seq_u[0];
    qp.blower = lower;
    qp.sense = sense;
    if (setup_daqp(&qp, &work, &setup_time) < 0) {
        fprintf(stderr, "DAQP setup failed\n");
        return 1;
    }
    memset(&res, 0, sizeof(res));
    res.x = x_out;
    res.lam = lam_out;
    for (k = 0; k < SEQ_N; ++k) {
        bench_daqp_warm_solve(k);
        printf("%.17g %d %d\n", x_out[0], res.iter, res.exitflag);
    }
    free_daqp_workspace(&work);
    return 0;
}
