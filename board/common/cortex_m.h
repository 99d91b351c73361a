/* The few ARMv7-M system registers the boards use, named as the ARMv7-M Architecture Reference
 * Manual (DDI 0403E) spells them: section B3.2 (System Control Space: SCB, CPACR, FPU) and
 * B3.3 (SysTick), B3.4 (NVIC). Only what is used is listed. */
#ifndef CORTEX_M_H
#define CORTEX_M_H

#include <stdint.h>

#define REG32(addr) (*(volatile uint32_t *)(addr))

/* B3.2.2: Vector Table Offset, Coprocessor Access Control. */
#define SCB_VTOR    REG32(0xE000ED08u)
#define SCB_CPACR   REG32(0xE000ED88u)
#define CPACR_CP10_CP11_FULL 0x00F00000u   /* CP10 and CP11 (the FPU), bits 20..23: full access */

/* B3.2.2: Configurable Fault Status, HardFault Status, the fault addresses (for the fault
 * record), System Handler Control and State (enables MemManage, BusFault, UsageFault, so that
 * they are not escalated to HardFault), Application Interrupt and Reset Control (SYSRESETREQ). */
#define SCB_AIRCR   REG32(0xE000ED0Cu)
#define SCB_SHCSR   REG32(0xE000ED24u)
#define SCB_CFSR    REG32(0xE000ED28u)
#define SCB_HFSR    REG32(0xE000ED2Cu)
#define SCB_MMFAR   REG32(0xE000ED34u)
#define SCB_BFAR    REG32(0xE000ED38u)
#define AIRCR_SYSRESETREQ  0x05FA0004u   /* VECTKEY 0x05FA, bit 2 */
#define SHCSR_FAULTS_ENA   0x00070000u   /* MEMFAULTENA, BUSFAULTENA, USGFAULTENA: bits 16..18 */
#define CFSR_MSTKERR       (1u << 4)     /* MemManage on the exception entry's stacking */
#define CFSR_STKERR        0x00001000u   /* bit 12: BusFault on it */

/* B3.5 (PMSAv7): the MPU. RASR: ENABLE bit 0, SIZE bits 1..5 (2^(SIZE + 1) bytes), AP bits
 * 24..26 (0: no access), XN bit 28. CTRL: ENABLE bit 0, PRIVDEFENA bit 2 (the default map
 * elsewhere). */
#define MPU_CTRL    REG32(0xE000ED94u)
#define MPU_RNR     REG32(0xE000ED98u)
#define MPU_RBAR    REG32(0xE000ED9Cu)
#define MPU_RASR    REG32(0xE000EDA0u)
#define MPU_CTRL_ENABLE_PRIVDEF 5u
#define MPU_RASR_NOACCESS_XN_32B 0x10000009u   /* XN, AP 0, SIZE 4 (32 B), ENABLE */

/* B3.3.2: SysTick (24-bit down counter). */
#define SYST_CSR    REG32(0xE000E010u)
#define SYST_RVR    REG32(0xE000E014u)
#define SYST_CVR    REG32(0xE000E018u)
#define SYST_CSR_ENABLE    (1u << 0)
#define SYST_CSR_CLKSOURCE (1u << 2)   /* 1: processor clock */

/* C1.8 (Debug): DWT cycle counter, enabled through DEMCR.TRCENA. */
#define DEMCR       REG32(0xE000EDFCu)
#define DEMCR_TRCENA (1u << 24)
#define DWT_CTRL    REG32(0xE0001000u)
#define DWT_CYCCNT  REG32(0xE0001004u)
#define DWT_CTRL_CYCCNTENA (1u << 0)

/* B3.4.3: NVIC set-enable and priority (8 bits per interrupt, implemented bits at the top). */
#define NVIC_ISER(n) REG32(0xE000E100u + (4u * (uint32_t)(n)))
#define NVIC_IPR_BYTE(irq) (*(volatile uint8_t *)(0xE000E400u + (uint32_t)(irq)))

static inline void nvic_enable(uint32_t irq, uint8_t priority)
{
    NVIC_IPR_BYTE(irq) = priority;
    NVIC_ISER(irq >> 5) = 1u << (irq & 31u);
}

static inline void cpu_dsb(void) { __asm__ volatile("dsb" ::: "memory"); }
static inline void cpu_isb(void) { __asm__ volatile("isb" ::: "memory"); }
static inline void cpu_wfi(void) { __asm__ volatile("wfi" ::: "memory"); }
static inline void cpu_irq_enable(void) { __asm__ volatile("cpsie i" ::: "memory"); }
static inline void cpu_irq_disable(void) { __asm__ volatile("cpsid i" ::: "memory"); }

/* The vector table: initial stack pointer, then handlers (B1.5.3); each board defines it. */
typedef void (*vector_fn)(void);
extern const vector_fn vector_table[];

/* Start-up (board/common/startup.c): the reset handler every board's table points at, and the
 * handler for anything unexpected. A board may define its own HardFault_Handler. */
void Reset_Handler(void);
void Default_Handler(void);
void NMI_Handler(void);
void HardFault_Handler(void);

/* Each board's main(): the reset handler calls it once .data and .bss are set up. */
int main(void);

#endif
