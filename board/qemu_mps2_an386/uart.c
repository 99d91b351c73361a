/* UART0 and UART1 of the MPS2 board, polled (CMSDK TRM DDI 0479C section 4.3). qemu sends each byte to
 * -serial at once; on a real MPS2 the loop waits for the transmit buffer. */
#include "mps2.h"

/* 25 MHz / 115200 baud; the CMSDK UART needs BAUDDIV >= 16. */
#define UART_BAUDDIV (MPS2_CLK_HZ / 115200u)

void mps2_uart_init(void)
{
    UART0->BAUDDIV = UART_BAUDDIV;
    UART0->CTRL = UART_CTRL_TXEN;
    UART1->BAUDDIV = UART_BAUDDIV;
    UART1->CTRL = UART_CTRL_TXEN;
}

void mps2_uart_write(cmsdk_uart_t *u, const uint8_t *buf, uint32_t len)
{
    uint32_t i;
    for (i = 0; i < len; i++) {
        while ((u->STATE & UART_STATE_TXFULL) != 0u) {
        }
        u->DATA = buf[i];
    }
}
