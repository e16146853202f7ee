/* What startup.c and main.c share about the board and the memory map (link.ld). */
#ifndef BOARD_H
#define BOARD_H

#include <stdint.h>

/* Fill value of unused stack, the same as cortex-m-rt's, so both firmwares measure alike. */
#define STACK_PAINT 0xCCCCCCCCu

/* Linker-script symbols: only their addresses are used. */
extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _stack_bottom, _stack_top;

static inline uintptr_t current_sp(void)
{
    uintptr_t sp;
    __asm__ volatile("mov %0, sp" : "=r"(sp));
    return sp;
}

#endif
