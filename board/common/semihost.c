/* Semihosting calls (see semihost.h). Each is one BKPT 0xAB; the "memory" clobber makes the
 * compiler store the parameter block before the call and reload what the host wrote. */
#include "semihost.h"

#include <stddef.h>

enum {
    SYS_OPEN = 0x01,
    SYS_CLOSE = 0x02,
    SYS_WRITE0 = 0x04,
    SYS_WRITE = 0x05,
    SYS_READ = 0x06,
    SYS_GET_CMDLINE = 0x15,
    SYS_EXIT_EXTENDED = 0x20
};
#define ADP_STOPPED_APPLICATION_EXIT 0x20026u

static int32_t sh_call(uint32_t op, const void *arg)
{
    register uint32_t r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
    return (int32_t)r0;
}

static uint32_t str_len(const char *s)
{
    uint32_t n = 0;
    while (s[n] != '\0') {
        n++;
    }
    return n;
}

int32_t sh_open(const char *name, uint32_t mode)
{
    const uint32_t arg[3] = {(uint32_t)(uintptr_t)name, mode, str_len(name)};
    return sh_call(SYS_OPEN, arg);
}

int32_t sh_close(int32_t fd)
{
    const uint32_t arg[1] = {(uint32_t)fd};
    return sh_call(SYS_CLOSE, arg);
}

int32_t sh_read(int32_t fd, void *buf, uint32_t len)
{
    const uint32_t arg[3] = {(uint32_t)fd, (uint32_t)(uintptr_t)buf, len};
    int32_t left = sh_call(SYS_READ, arg);   /* bytes NOT read */
    int32_t got = -1;
    if ((left >= 0) && ((uint32_t)left <= len)) {
        uint32_t n = len - (uint32_t)left;
        got = (int32_t)n;
    }
    return got;
}

int32_t sh_write(int32_t fd, const void *buf, uint32_t len)
{
    const uint32_t arg[3] = {(uint32_t)fd, (uint32_t)(uintptr_t)buf, len};
    return (sh_call(SYS_WRITE, arg) == 0) ? 0 : -1;   /* returns bytes NOT written */
}

void sh_write0(const char *s)
{
    (void)sh_call(SYS_WRITE0, s);
}

int32_t sh_cmdline(char *buf, uint32_t len)
{
    uint32_t arg[2] = {(uint32_t)(uintptr_t)buf, len};
    int32_t rc = -1;
    if ((len != 0u) && (sh_call(SYS_GET_CMDLINE, arg) == 0)) {
        buf[(arg[1] < len) ? arg[1] : (len - 1u)] = '\0';
        rc = 0;
    }
    return rc;
}

void sh_exit(uint32_t status)
{
    const uint32_t arg[2] = {ADP_STOPPED_APPLICATION_EXIT, status};
    for (;;) {
        (void)sh_call(SYS_EXIT_EXTENDED, arg);
    }
}

void sh_put_u32(uint32_t v)
{
    char buf[11];
    size_t i = (sizeof buf) - 1u;
    uint32_t rest = v;
    buf[i] = '\0';
    do {
        i--;
        buf[i] = (char)('0' + (rest % 10u));
        rest /= 10u;
    } while (rest != 0u);
    sh_write0(&buf[i]);
}
