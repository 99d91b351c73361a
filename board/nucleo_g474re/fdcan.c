/* FDCAN1, classic CAN, transmit only (see fdcan.h). Register level, RM0440 "FD controller area
 * network (FDCAN)"; the register and bit names are RM0440's (board/nucleo_g474re/stm32g474.h).
 *
 * Bit timing, sample point at 87.5 % as CiA recommends for 500 kbit/s, chosen at run time from
 * the clock source (clock.c, g474_status.h), FDCAN_CKDIV = /1:
 *   HSE: kernel clock HSE 24 MHz (RCC_CCIPR.FDCANSEL = 00), prescaler 3: tq = 125 ns, 16 tq
 *     per bit; sync 1 + TSEG1 13 + TSEG2 2: 14 / 16 = 87.5 % exactly; SJW 2 (= TSEG2, the most).
 *     At 170 MHz a bit is 340 clocks and no whole number of tq gives 87.5 %, hence HSE.
 *   HSI16 fallback (no HSE): kernel clock PCLK1 170 MHz (FDCANSEL = 10), prescaler 4: tq =
 *     23.5 ns, 85 tq per bit; 1 + 73 + 11: 74 / 85 = 87.06 %, the closest to 87.5 % without
 *     exceeding it that 340 clocks allow (170 tq, 148 / 170, is the same point); SJW 11.
 *     (340 tq would need TSEG1 > 256, more than NTSEG1's 8 bits.)
 * Tx: the 3-element Tx FIFO of the fixed message RAM (at 0x278), in order (TXBC.TFQM = 0),
 * fed from a software queue of 8 frames: one cycle (6 frames) fits while the bus takes about
 * 230 us per frame. Rx: one standard filter element (classic, mask 0x7FF) stores frames on
 * can_calib.xcp_cmd_id in Rx FIFO 0 (3 elements, blocking: a full FIFO drops the newest and
 * counts it); RXGFC rejects every other frame, remote frames and extended ones (the bus still
 * gets our ACKs from the protocol engine). The background loop drains the FIFO (fdcan_rx). */
#include "fdcan.h"

#include "clock.h"
#include "g474_status.h"
#include "stm32g474.h"

/* HSE timing */
#define CAN_HSE_NBRP 3u
#define CAN_HSE_TSEG1 13u
#define CAN_HSE_TSEG2 2u
#define CAN_HSE_SJW 2u
#define CAN_HSE_TQ (1u + CAN_HSE_TSEG1 + CAN_HSE_TSEG2)
/* HSI16 fallback timing, from PCLK1 */
#define CAN_PCLK_NBRP 4u
#define CAN_PCLK_TSEG1 73u
#define CAN_PCLK_TSEG2 11u
#define CAN_PCLK_SJW 11u
#define CAN_PCLK_TQ (1u + CAN_PCLK_TSEG1 + CAN_PCLK_TSEG2)
typedef char can_bit_timing_is_500k[((HSE_HZ / (CAN_HSE_NBRP * CAN_HSE_TQ)) == CAN_BITRATE) &&
                                    ((HSE_HZ % (CAN_HSE_NBRP * CAN_HSE_TQ)) == 0u) ? 1 : -1];
typedef char can_fallback_bit_timing_is_500k[((SYSCLK_HZ / (CAN_PCLK_NBRP * CAN_PCLK_TQ)) == CAN_BITRATE) &&
                                             ((SYSCLK_HZ % (CAN_PCLK_NBRP * CAN_PCLK_TQ)) == 0u) ? 1 : -1];
/* sample point (sync + TSEG1) / tq: 87.5 % exactly from HSE; from PCLK1 in (87.0 %, 87.5 %] */
typedef char can_sample_point_is_87_5[((1u + CAN_HSE_TSEG1) * 1000u == 875u * CAN_HSE_TQ) ? 1 : -1];
typedef char can_fallback_sample_point_near_87_5[(((1u + CAN_PCLK_TSEG1) * 1000u <= 875u * CAN_PCLK_TQ) &&
                                                  ((1u + CAN_PCLK_TSEG1) * 1000u > 870u * CAN_PCLK_TQ))
                                                 ? 1 : -1];
/* the fields' widths (NBTP, stm32g474xx.h): NTSEG1 <= 256, NTSEG2 and NSJW <= 128, NBRP <= 512;
 * SJW no longer than phase 2 */
typedef char can_timing_fits_nbtp[((CAN_HSE_TSEG1 <= 256u) && (CAN_PCLK_TSEG1 <= 256u) &&
                                   (CAN_HSE_TSEG2 <= 128u) && (CAN_PCLK_TSEG2 <= 128u) &&
                                   (CAN_HSE_SJW <= CAN_HSE_TSEG2) && (CAN_PCLK_SJW <= CAN_PCLK_TSEG2) &&
                                   (CAN_HSE_NBRP <= 512u) && (CAN_PCLK_NBRP <= 512u))
                                  ? 1 : -1];

#define QUEUE 8u   /* power of two */
typedef struct {
    can_frame_t f;
    uint32_t len;   /* data bytes, 0..8 */
} queued_t;
static queued_t queue[QUEUE];
static uint32_t q_head, q_tail;
fdcan_stats_t fdcan_stats;

static void pin_af9(uint32_t pin)
{
    GPIOA->MODER = (GPIOA->MODER & ~(3u << (2u * pin))) | (2u << (2u * pin));
    GPIOA->OSPEEDR |= 2u << (2u * pin);
    GPIOA->AFR[pin / 8u] = (GPIOA->AFR[pin / 8u] & ~(0xFu << (4u * (pin % 8u)))) |
                           (9u << (4u * (pin % 8u)));
}

/* NBTP holds each value less one (RM0440 FDCAN_NBTP) */
static uint32_t nbtp_value(uint32_t brp, uint32_t tseg1, uint32_t tseg2, uint32_t sjw)
{
    return ((sjw - 1u) << FDCAN_NBTP_NSJW_Pos) | ((brp - 1u) << FDCAN_NBTP_NBRP_Pos) |
           ((tseg1 - 1u) << FDCAN_NBTP_NTSEG1_Pos) | ((tseg2 - 1u) << FDCAN_NBTP_NTSEG2_Pos);
}

void fdcan_init(void)
{
    uint32_t i;
    uint32_t sel;
    uint32_t nbtp;
    if (g474_clock_source() == G474_CLOCK_HSE) {
        sel = RCC_CCIPR_FDCANSEL_HSE;
        nbtp = nbtp_value(CAN_HSE_NBRP, CAN_HSE_TSEG1, CAN_HSE_TSEG2, CAN_HSE_SJW);
    } else {
        sel = RCC_CCIPR_FDCANSEL_PCLK1;
        nbtp = nbtp_value(CAN_PCLK_NBRP, CAN_PCLK_TSEG1, CAN_PCLK_TSEG2, CAN_PCLK_SJW);
    }
    RCC->CCIPR = (RCC->CCIPR & ~(3u << RCC_CCIPR_FDCANSEL_Pos)) | (sel << RCC_CCIPR_FDCANSEL_Pos);
    RCC->AHB2ENR |= RCC_AHB2ENR_GPIOAEN;
    RCC->APB1ENR1 |= RCC_APB1ENR1_FDCANEN;
    (void)RCC->APB1ENR1;
    pin_af9(11u);   /* FDCAN1_RX */
    pin_af9(12u);   /* FDCAN1_TX */

    /* "Software initialization": INIT, wait for it to read back, then CCE opens the
     * configuration registers. */
    FDCAN1->CCCR = FDCAN_CCCR_INIT;
    while ((FDCAN1->CCCR & FDCAN_CCCR_INIT) == 0u) {
    }
    FDCAN1->CCCR = FDCAN_CCCR_INIT | FDCAN_CCCR_CCE;   /* FDOE = BRSE = 0: classic CAN */
    FDCAN_CKDIV = 0;
    FDCAN1->NBTP = nbtp;
    /* the message RAM is not cleared by reset: write the one filter element before use */
    ((reg32_t *)(FDCAN1_RAM + FDCAN_RAM_FLSSA))[0] =
        (2u << FDCAN_SFE_SFT_Pos) | (1u << FDCAN_SFE_SFEC_Pos) |
        ((can_calib.xcp_cmd_id & 0x7FFu) << FDCAN_SFE_SFID1_Pos) | (0x7FFu << FDCAN_SFE_SFID2_Pos);
    FDCAN1->RXGFC = (1u << FDCAN_RXGFC_LSS_Pos) | (2u << FDCAN_RXGFC_ANFS_Pos) |
                    (2u << FDCAN_RXGFC_ANFE_Pos) | FDCAN_RXGFC_RRFS | FDCAN_RXGFC_RRFE;
    FDCAN1->TXBC = 0;   /* Tx FIFO mode */
    FDCAN1->IE = 0;
    /* The message RAM is not cleared by reset: clear the Tx elements once. */
    for (i = 0; i < (FDCAN_TXFQ_N * FDCAN_RAM_ELEM_WORDS); i++) {
        ((reg32_t *)(FDCAN1_RAM + FDCAN_RAM_TXFQ))[i] = 0;
    }
    /* Leave INIT: the controller joins the bus after 11 recessive bits. */
    FDCAN1->CCCR = 0;
    while ((FDCAN1->CCCR & FDCAN_CCCR_INIT) != 0u) {
    }
}

void fdcan_send_len(const can_frame_t *f, uint32_t len)
{
    if ((q_head - q_tail) >= QUEUE) {
        fdcan_stats.dropped++;
    } else {
        queue[q_head & (QUEUE - 1u)].f = *f;
        queue[q_head & (QUEUE - 1u)].len = (len < CAN_DLC) ? len : CAN_DLC;
        q_head++;
        fdcan_stats.queued++;
        fdcan_pump();
    }
}

void fdcan_send(const can_frame_t *f, uint32_t sample, void *ctx)
{
    (void)sample;
    (void)ctx;
    fdcan_send_len(f, CAN_DLC);
}

uint32_t fdcan_rx(can_frame_t *f, uint32_t *len)
{
    uint32_t got = 0u;
    const uint32_t st = FDCAN1->RXF0S;
    if ((st & FDCAN_RXF0S_RF0L) != 0u) {
        FDCAN1->IR = FDCAN_IR_RF0L;   /* (RF0L follows IR.RF0L) */
        fdcan_stats.rx_lost++;
    }
    if (((st >> FDCAN_RXF0S_F0FL_Pos) & 0xFu) != 0u) {
        const uint32_t gi = (st >> FDCAN_RXF0S_F0GI_Pos) & 3u;
        const reg32_t *e = &((const reg32_t *)(FDCAN1_RAM + FDCAN_RAM_RXF0))[gi * FDCAN_RAM_ELEM_WORDS];
        const uint32_t w0 = e[0];
        const uint32_t dlc = (e[1] >> FDCAN_R1_DLC_Pos) & 0xFu;
        const uint32_t d0 = e[2];
        const uint32_t d1 = e[3];
        uint32_t i;
        FDCAN1->RXF0A = gi << FDCAN_RXF0A_F0AI_Pos;
        f->id = (w0 >> FDCAN_R0_ID_Pos) & 0x7FFu;
        *len = (dlc < CAN_DLC) ? dlc : CAN_DLC;   /* classic CAN: DLC 9..15 is 8 bytes */
        for (i = 0u; i < 4u; i++) {
            f->data[i] = (uint8_t)(d0 >> (8u * i));
            f->data[i + 4u] = (uint8_t)(d1 >> (8u * i));
        }
        /* the filter takes only standard data frames; anything else is no command */
        if ((w0 & (FDCAN_R0_XTD | FDCAN_R0_RTR)) == 0u) {
            got = 1u;
        }
        fdcan_stats.received++;
    }
    return got;
}

void fdcan_pump(void)
{
    /* Bus off sets INIT (RM0440 "Bus-off recovery"): clearing it rejoins the bus after 129
     * times 11 recessive bits; until then the Tx FIFO waits and the queue fills. */
    if ((FDCAN1->CCCR & FDCAN_CCCR_INIT) != 0u) {
        FDCAN1->CCCR = 0;
        fdcan_stats.bus_off++;
    }
    while ((q_tail != q_head) && ((FDCAN1->TXFQS & FDCAN_TXFQS_TFQF) == 0u)) {
        const can_frame_t *f = &queue[q_tail & (QUEUE - 1u)].f;
        uint32_t put = (FDCAN1->TXFQS >> FDCAN_TXFQS_TFQPI_Pos) & 3u;
        reg32_t *e = &((reg32_t *)(FDCAN1_RAM + FDCAN_RAM_TXFQ))[put * FDCAN_RAM_ELEM_WORDS];
        e[0] = f->id << FDCAN_T0_ID_Pos;                    /* standard ID, data frame */
        e[1] = queue[q_tail & (QUEUE - 1u)].len << FDCAN_T1_DLC_Pos;   /* classic, no Tx event */
        e[2] = (uint32_t)f->data[0] | ((uint32_t)f->data[1] << 8) | ((uint32_t)f->data[2] << 16) |
               ((uint32_t)f->data[3] << 24);
        e[3] = (uint32_t)f->data[4] | ((uint32_t)f->data[5] << 8) | ((uint32_t)f->data[6] << 16) |
               ((uint32_t)f->data[7] << 24);
        FDCAN1->TXBAR = 1u << put;
        q_tail++;
        fdcan_stats.sent++;
    }
}
