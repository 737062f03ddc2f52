/* pil_main.c: runs one controller over a recorded input sequence and reports a hash of all
 * outputs and the ticks spent in the step function. The same file runs on the emulated
 * Cortex-M and on the host; equal hashes mean bit-identical outputs.
 *
 * Build with -DPIL_PREFIX=k2_ampc_f32 -DPIL_HEADER='"k2_ampc_f32.h"'
 * -DPIL_INPUTS='"k2_ampc_f32_inputs.h"' (the inputs header defines PIL_N, pil_p_meas[],
 * pil_p_ref[]). */
#include <stdint.h>

#include PIL_HEADER
#include "pil_io.h"
#include PIL_INPUTS

#define PIL_CAT2(a, b) a##b
#define PIL_CAT(a, b) PIL_CAT2(a, b)
#define PFX(name) PIL_CAT(PIL_PREFIX, name)

/* -DPIL_BASELINE runs the hand-written baseline (c_harness/k2_ampc_baseline.c) instead of
 * the generated step, on the generated state and calibration */
#ifdef PIL_BASELINE
void PFX(_baseline_step)(PFX(_state) *s, const PFX(_calib) *c, PFX(_real) p_meas,
                         PFX(_real) p_ref, PFX(_out) *out);
#define PIL_STEP PFX(_baseline_step)
#else
#define PIL_STEP PFX(_step)
#endif

/* the integrator's instances: the A2L measurements name PFX(_out_inst) */
PFX(_out) PFX(_out_inst);
PFX(_state) PFX(_state_inst);

/* -DPIL_CALIB=name: the step reads a RAM instance of that name (codegen --calib-symbol),
 * copied from the default at start-up, which a debugger writes through its A2L address
 * when the run stops in pil_write_point, halfway; -DPIL_WRITE_FIELD=f -DPIL_WRITE_VALUE=v
 * make the same write in C there instead (the host's reference of that run) */
#ifdef PIL_CALIB
PFX(_calib) PIL_CALIB;
#define PIL_CALIB_ADDR (&PIL_CALIB)
#else
#define PIL_CALIB_ADDR (&PFX(_calib_default))
#endif

void pil_write_point(void) __attribute__((noinline));
void pil_write_point(void)
{
#ifdef PIL_WRITE_FIELD
    PIL_CALIB.PIL_WRITE_FIELD = PIL_WRITE_VALUE;
#endif
    __asm volatile("" ::: "memory");
}

#define PIL_SPIN_N 100000u
#define PIL_STACK_PAINT 0xA5A5A5A5u

#ifdef PIL_TARGET
extern uint32_t _stack_bottom;

static uint32_t stack_pointer(void)
{
    uint32_t sp;
    __asm volatile("mov %0, sp" : "=r"(sp));
    return sp;
}

/* fill the unused stack below the present frame with a pattern */
static void paint_stack(void)
{
    volatile uint32_t *word = &_stack_bottom;
    uint32_t limit = stack_pointer() - 64u;
    while ((uint32_t)word < limit) {
        *word++ = PIL_STACK_PAINT;
    }
}

/* lowest address whose pattern was overwritten: the deepest the stack went */
static uint32_t stack_low_water(void)
{
    const volatile uint32_t *word = &_stack_bottom;
    while (*word == PIL_STACK_PAINT) {
        ++word;
    }
    return (uint32_t)word;
}
#endif

static uint32_t fnv1a(uint32_t hash, const void *data, uint32_t size)
{
    const unsigned char *bytes = (const unsigned char *)data;
    uint32_t i;
    for (i = 0u; i < size; ++i) {
        hash = (hash ^ bytes[i]) * 16777619u;
    }
    return hash;
}

static void print_u32(const char *label, uint32_t value, int hex)
{
    char text[48];
    char digits[12];
    int n = 0, i = 0, j;
    while (label[i] != '\0' && i < 30) {
        text[i] = label[i];
        ++i;
    }
    do {
        uint32_t d = hex ? (value & 0xFu) : (value % 10u);
        digits[n++] = (char)((d < 10u) ? ('0' + d) : ('a' + d - 10u));
        value = hex ? (value >> 4) : (value / 10u);
    } while (value != 0u && n < 11);
    for (j = n - 1; j >= 0; --j) {
        text[i++] = digits[j];
    }
    text[i++] = '\n';
    text[i] = '\0';
    pil_print(text);
}

int main(void)
{
    uint32_t hash = 2166136261u, ticks_total = 0u, ticks_max = 0u, t0, dt, k;
    uint32_t spin_ticks, empty_ticks;

    pil_ticks_start();
    t0 = pil_ticks();
    pil_spin(PIL_SPIN_N);
    spin_ticks = pil_ticks_since(t0);
    print_u32("spin_instructions=", 2u * PIL_SPIN_N, 0);
    print_u32("spin_ticks=", spin_ticks, 0);
    t0 = pil_ticks();
    empty_ticks = pil_ticks_since(t0);
    print_u32("empty_ticks=", empty_ticks, 0);

#ifdef PIL_TARGET
    uint32_t sp_at_call;
    paint_stack();
    sp_at_call = stack_pointer();
#endif
#ifdef PIL_CALIB
    PIL_CALIB = PFX(_calib_default);
#endif
    PFX(_init)(&PFX(_state_inst), PIL_CALIB_ADDR);
    for (k = 0u; k < PIL_N; ++k) {
        if (k == PIL_N / 2u) {
            pil_write_point();
        }
        t0 = pil_ticks();
        PIL_STEP(&PFX(_state_inst), PIL_CALIB_ADDR, pil_p_meas[k], pil_p_ref[k],
                 &PFX(_out_inst));
        dt = pil_ticks_since(t0);
        ticks_total += dt;
        ticks_max = (dt > ticks_max) ? dt : ticks_max;
        hash = fnv1a(hash, &PFX(_out_inst).u, (uint32_t)sizeof(PFX(_out_inst).u));
        hash = fnv1a(hash, &PFX(_out_inst).status, (uint32_t)sizeof(PFX(_out_inst).status));
    }
    print_u32("steps=", PIL_N, 0);
    print_u32("hash=", hash, 1);
    print_u32("step_ticks_total=", ticks_total, 0);
    print_u32("step_ticks_max=", ticks_max, 0);
    if (spin_ticks > 0u) {
        /* instructions per step x100: step ticks (less the reading overhead) converted
         * with the instructions-per-tick ratio of the calibration loop */
        uint64_t step_ticks = (uint64_t)ticks_total - (uint64_t)empty_ticks * PIL_N;
        uint64_t x100 = step_ticks * (2u * PIL_SPIN_N) * 100u / ((uint64_t)spin_ticks * PIL_N);
        print_u32("instructions_per_step_x100=", (uint32_t)x100, 0);
    }
#ifdef PIL_TARGET
    /* the call frames below main's: the controller and the libm functions it calls */
    print_u32("controller_stack_bytes=", sp_at_call - stack_low_water(), 0);
#endif
    return 0;
}
