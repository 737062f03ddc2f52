/* pil_io_semihost.c: ARM semihosting output and exit, SysTick as the tick counter.
 * Under QEMU's -icount the virtual clock advances a fixed time per instruction, so the
 * SysTick count is an exact, repeatable instruction count (after calibration). */
#include "pil_io.h"

#define SYS_WRITE0 0x04
#define SYS_EXIT 0x18
#define ADP_STOPPED_APPLICATION_EXIT 0x20026
#define ADP_STOPPED_RUN_TIME_ERROR 0x20023

#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)
#define SYST_MASK 0x00FFFFFFu

static uint32_t pil_semihost(uint32_t op, const void *arg)
{
    register uint32_t r0 __asm("r0") = op;
    register const void *r1 __asm("r1") = arg;
    __asm volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

void pil_print(const char *text)
{
    (void)pil_semihost(SYS_WRITE0, text);
}

void pil_exit(int code)
{
    uint32_t reason = (code == 0) ? ADP_STOPPED_APPLICATION_EXIT : ADP_STOPPED_RUN_TIME_ERROR;
    (void)pil_semihost(SYS_EXIT, (const void *)reason);
    for (;;) {
    }
}

void pil_ticks_start(void)
{
    SYST_CSR = 0u;
    SYST_RVR = SYST_MASK;
    SYST_CVR = 0u;
    SYST_CSR = 5u; /* enable, processor clock, no interrupt */
}

uint32_t pil_ticks(void)
{
    return SYST_MASK - SYST_CVR; /* SysTick counts down; this counts up */
}

uint32_t pil_ticks_since(uint32_t start)
{
    return (pil_ticks() - start) & SYST_MASK; /* exact for intervals below 2^24 ticks */
}

void pil_spin(uint32_t n)
{
    __asm volatile("1:\n\tsubs %0, %0, #1\n\tbne 1b" : "+r"(n) : : "cc");
}
