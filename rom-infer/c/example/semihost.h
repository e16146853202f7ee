/* ARM semihosting (the host debugger, here QEMU, services `bkpt 0xAB`): console output and
   exit with a status, which is all the example needs. */
#ifndef SEMIHOST_H
#define SEMIHOST_H

#include <stddef.h>
#include <stdint.h>

enum {
    SYS_OPEN = 0x01,
    SYS_WRITE = 0x05,
    SYS_EXIT = 0x18,
    /* SYS_EXIT reasons: QEMU exits with status 0 for the first, 1 for the second. */
    ADP_STOPPED_APPLICATION_EXIT = 0x20026,
    ADP_STOPPED_RUN_TIME_ERROR = 0x20023,
};

static inline uintptr_t semihost(uintptr_t op, const void *arg)
{
    register uintptr_t r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

/* Handle of the host's console (":tt" opened for writing, mode 4 = "w"). */
static inline uintptr_t semihost_stdout(void)
{
    static const char name[] = ":tt";
    const uintptr_t args[3] = {(uintptr_t)name, 4, sizeof name - 1};
    return semihost(SYS_OPEN, args);
}

static inline void semihost_write(uintptr_t handle, const char *buf, size_t len)
{
    const uintptr_t args[3] = {handle, (uintptr_t)buf, len};
    (void)semihost(SYS_WRITE, args);
}

static inline __attribute__((noreturn)) void semihost_exit(int failed)
{
    (void)semihost(SYS_EXIT,
                   (const void *)(uintptr_t)(failed ? ADP_STOPPED_RUN_TIME_ERROR
                                                    : ADP_STOPPED_APPLICATION_EXIT));
    for (;;) {
    }
}

#endif
