/* startup.c: reset handler and vector table for the bare-metal PIL harness (Cortex-M4F/M7). */
#include <stdint.h>

#include "pil_io.h"

extern uint32_t _data_load, _data_start, _data_end, _bss_start, _bss_end, _stack_top;
extern int main(void);

void pil_reset(void);
void pil_fault(void);

/* a fault ends the run with a failure instead of hanging the emulator */
void pil_fault(void)
{
    pil_print("PIL FAULT\n");
    pil_exit(3);
}

/* the first entry is the initial stack pointer, the others handlers */
typedef union {
    const void *stack_top;
    void (*handler)(void);
} pil_vector;

__attribute__((section(".vectors"), used)) static const pil_vector vectors[16] = {
    {.stack_top = &_stack_top}, {.handler = pil_reset}, {.handler = pil_fault},
    {.handler = pil_fault}, {.handler = pil_fault}, {.handler = pil_fault},
    {.handler = pil_fault}, {0}, {0}, {0}, {0}, {.handler = pil_fault},
    {.handler = pil_fault}, {0}, {.handler = pil_fault}, {.handler = pil_fault},
};

void pil_reset(void)
{
    uint32_t *src = &_data_load;
    uint32_t *dst = &_data_start;
    volatile uint32_t *const cpacr = (volatile uint32_t *)0xE000ED88u;
    while (dst < &_data_end) {
        *dst++ = *src++;
    }
    for (dst = &_bss_start; dst < &_bss_end; ++dst) {
        *dst = 0u;
    }
    *cpacr |= 0xFu << 20; /* CP10 and CP11 (the FPU): full access */
    __asm volatile("dsb\n\tisb" ::: "memory");
    pil_exit(main());
}
