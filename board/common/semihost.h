/* Arm semihosting: the debugger or emulator does the I/O when the core executes BKPT 0xAB
 * (Thumb) with r0 = operation and r1 = a parameter block ("Semihosting for AArch32 and
 * AArch64", Arm, version 2.0, chapter 5 "Semihosting operations"). Used by the QEMU board
 * (qemu-system-arm -semihosting-config enable=on,target=native). Without a host attached
 * BKPT is a fault: never call these on a board that runs standalone. */
#ifndef SEMIHOST_H
#define SEMIHOST_H

#include <stdint.h>

/* SYS_OPEN modes (ISO C fopen mode index, section 5.2): */
#define SH_MODE_RB 1u   /* "rb" */
#define SH_MODE_WB 5u   /* "wb" */

/* A host file handle (> 0), or -1. */
int32_t sh_open(const char *name, uint32_t mode);
int32_t sh_close(int32_t fd);
/* Bytes read (0 at end of file), or -1. */
int32_t sh_read(int32_t fd, void *buf, uint32_t len);
/* 0 when all `len` bytes were written, else -1. */
int32_t sh_write(int32_t fd, const void *buf, uint32_t len);
/* A NUL-terminated string to the host's console (QEMU: stderr). */
void sh_write0(const char *s);
/* The command line (QEMU: -semihosting-config ...,arg=A,arg=B gives "A B"), NUL-terminated
 * in buf. 0, or -1 if it does not fit. */
int32_t sh_cmdline(char *buf, uint32_t len);
/* End the run with an exit status (SYS_EXIT_EXTENDED, reason ADP_Stopped_ApplicationExit). */
__attribute__((noreturn)) void sh_exit(uint32_t status);

/* A decimal number to the host's console. */
void sh_put_u32(uint32_t v);

#endif
