/* pil_io.h: what the PIL driver needs of its platform: print, exit, a tick counter. */
#ifndef PIL_IO_H
#define PIL_IO_H

#include <stdint.h>

void pil_print(const char *text);
void pil_exit(int code);
void pil_ticks_start(void);
uint32_t pil_ticks(void);                 /* a free-running tick count */
uint32_t pil_ticks_since(uint32_t start); /* ticks elapsed since a pil_ticks() reading */
/* a loop of exactly 2 * n instructions, to calibrate instructions per tick */
void pil_spin(uint32_t n);

#endif
