/* batch_step.c: steps B instances of one generated controller per call.
 *
 * Compiled together with the generated <prefix>.c (BATCH_PREFIX, BATCH_HEADER set by the
 * build): each instance has its own state and its own calibration, and each is stepped by
 * the generated <prefix>_step exactly as on the ECU, so a batch equals B single runs bit for
 * bit. Inputs and outputs are arrays in the controller's real type; the command and the
 * status go to separate arrays so that numpy can view them without copies.
 */
#include <stddef.h>
#include <stdint.h>
#include BATCH_HEADER

#define CAT2(a, b) a##b
#define CAT(a, b) CAT2(a, b)
#define PFX(name) CAT(BATCH_PREFIX, name)

void PFX(_batch_init)(int n, PFX(_state) *states, const PFX(_calib) *calibs)
{
    int i;
    for (i = 0; i < n; ++i) {
        PFX(_init)(&states[i], &calibs[i]);
    }
}

void PFX(_batch_step)(int n, PFX(_state) *states, const PFX(_calib) *calibs,
                      const PFX(_real) *p_meas, const PFX(_real) *p_ref,
                      PFX(_real) *u, uint32_t *status)
{
    int i;
    PFX(_out) out;
    for (i = 0; i < n; ++i) {
        PFX(_step)(&states[i], &calibs[i], p_meas[i], p_ref[i], &out);
        u[i] = out.u;
        status[i] = out.status;
    }
}
