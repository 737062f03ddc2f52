/* pil_io_host.c: the same PIL driver on the host, for the reference hash. */
#include <stdio.h>
#include <stdlib.h>

#include "pil_io.h"

void pil_print(const char *text)
{
    fputs(text, stdout);
}

void pil_exit(int code)
{
    exit(code);
}

void pil_ticks_start(void)
{
}

uint32_t pil_ticks(void)
{
    return 0u;
}

uint32_t pil_ticks_since(uint32_t start)
{
    return start - start;
}

void pil_spin(uint32_t n)
{
    (void)n;
}
