/* Bring-up image for the QEMU board, independent of the observer: prints one line on UART0
 * (stdout with -serial stdio), one on the semihosting console (stderr), and exits with the
 * status given as its first semihosting argument (0 without one). tests/sh/target_qemu.sh
 * checks all three, i.e. the vector table, start-up, UART and semihosting exit. */
#include <stdint.h>
#include "mps2.h"
#include "semihost.h"

int main(void)
{
    static const char hello[] = "hello from qemu_mps2_an386\n";
    /* .data and .bss must be set up by the reset handler: checked below. */
    static volatile uint32_t data_word = 0x5EED1234u;
    static volatile uint32_t bss_word;
    char cmd[64];
    uint32_t status = 0;

    mps2_uart_init();
    mps2_uart_write(UART0, (const uint8_t *)hello, (sizeof hello) - 1u);
    if ((data_word != 0x5EED1234u) || (bss_word != 0u)) {
        sh_write0("hello: .data/.bss not initialised\n");
        sh_exit(4);
    }
    if (sh_cmdline(cmd, sizeof cmd) == 0) {
        const char *p;
        /* QEMU passes the arguments only ("7"), or the image name first when there are none. */
        for (p = cmd; (*p >= '0') && (*p <= '9'); p++) {
            status = (status * 10u) + (uint32_t)(*p - '0');
        }
    }
    sh_write0("hello: semihosting ok\n");
    sh_exit(status);
}
