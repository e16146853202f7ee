/* Reset handler and vector table for the Cortex-M4F of QEMU's mps2-an386: enables the FPU,
   initialises .data and .bss, paints the free stack (for the high-water mark main reports),
   runs main and exits QEMU through semihosting with main's status. Any fault also exits, with
   failure, so a crash can never pass for a result. */
#include <stdint.h>

#include "board.h"
#include "semihost.h"

int main(void);
void reset_handler(void);

static void fault_handler(void)
{
    semihost_exit(1);
}

__attribute__((section(".vector_table"), used)) static void (*const vector_table[16])(void) = {
    (void (*)(void))(uintptr_t)&_stack_top, /* initial SP */
    reset_handler,
    fault_handler, /* NMI */
    fault_handler, /* HardFault */
    fault_handler, /* MemManage */
    fault_handler, /* BusFault */
    fault_handler, /* UsageFault */
    0,
    0,
    0,
    0,
    fault_handler, /* SVCall */
    fault_handler, /* DebugMonitor */
    0,
    fault_handler, /* PendSV */
    fault_handler, /* SysTick (never enabled as an interrupt) */
};

void reset_handler(void)
{
    /* CPACR: full access to CP10 and CP11 (the FPU) before any floating-point instruction. */
    volatile uint32_t *const cpacr = (volatile uint32_t *)0xE000ED88u;
    *cpacr |= 0xFu << 20;
    __asm__ volatile("dsb\n\tisb" ::: "memory");

    const uint32_t *src = &_sidata;
    for (uint32_t *dst = &_sdata; dst < &_edata;) {
        *dst++ = *src++;
    }
    for (uint32_t *dst = &_sbss; dst < &_ebss;) {
        *dst++ = 0;
    }
    const uintptr_t sp = current_sp();
    /* Up to a little below the current frame; this loop calls nothing. */
    for (volatile uint32_t *p = &_stack_bottom; (uintptr_t)p < sp - 64;) {
        *p++ = STACK_PAINT;
    }
    semihost_exit(main() != 0);
}
