/* The QEMU image's watchdog, its fault record's report and the self-tests that make both
 * happen (arguments, as main.c's):
 *   fault=stack   at block 10 the stack overflows, down into the MPU's guard (MemManage)
 *   fault=jump    at block 10 a call to 0xE00FF001, where nothing can execute (MemManage)
 *   stall=N       from block N on the main loop stops polling the background: the watchdog
 *                 is no longer fed, warns (NMI: the record) and resets
 *   flip=N        at block N one bit of the running calibration flips (the run-time check,
 *                 firmware/task/calib_scan.h, must refuse it within 1000 blocks)
 *   nowdog        the watchdog is not started (bench, which runs no PWM task, never starts it)
 * A pending record is reported at the boot after (one line on UART0 and on the semihosting
 * console, one EVO_FaultRecord frame as SLCAN on UART1) and the run ends with status 3. */
#ifndef SELFTEST_H
#define SELFTEST_H

#include <stdbool.h>
#include <stdint.h>

/* Whether word w is one of the arguments above (then taken). */
bool selftest_arg(const char *w);

/* First thing in main(): report a pending record and exit 3, else return. */
void selftest_boot(void);

/* After the tasks are set up: the MPU guard, the watchdog (unless nowdog or no PWM task). */
void selftest_start(bool pwm_task);

/* Every turn of the main loop: feed the watchdog when both tasks progressed, and the
 * self-tests' actions. Returns false while the background must not be polled (stall). */
bool selftest_poll(void);

/* The statistics line's part: " wdog_feeds=N calib_refusals=N calib_from=B flip_block=B". */
void selftest_stats(void);

#endif
