# QEMU mps2-an386 (Cortex-M4F): the emulated board. See board/README.md.
#   build/qemu_mps2_an386/hello.elf             bring-up: UART line, semihosting exit status
#   build/qemu_mps2_an386/qemu_mps2_an386.elf   the replay image: PWM task on TIMER0
include board/common/firmware.mk

BOARDS += qemu_mps2_an386
QEMU_B := qemu_mps2_an386
QEMU_LD := linker/qemu_mps2_an386.ld
QEMU_COMMON := board/common/startup.c board/common/libc_min.c board/common/semihost.c \
               board/common/fault.c firmware/comm/fault_rec.c firmware/comm/can_msg.c \
               firmware/crc32.c \
               board/qemu_mps2_an386/vectors.c board/qemu_mps2_an386/uart.c
qemu_mps2_an386_CFLAGS :=

$(eval $(call FW_BOARD,$(QEMU_B)))
$(eval $(call FW_IMAGE,$(QEMU_B),hello,$(QEMU_COMMON) board/qemu_mps2_an386/hello.c,$(QEMU_LD),))

# The replay image. On the interrupt's path: the HAL (TIMER0 handler, converter reads) and
# main.c's hook and measuring task.
QEMU_ISR := board/qemu_mps2_an386/hal_mps2.c board/qemu_mps2_an386/main.c
QEMU_SRCS := $(sort $(QEMU_COMMON) $(QEMU_ISR) $(FW_SRCS) $(FW_TASK_SRCS) $(FW_COMM_SRCS) \
             board/qemu_mps2_an386/slcan.c board/qemu_mps2_an386/selftest.c board/common/xcp_board.c)
$(eval $(call FW_IMAGE,$(QEMU_B),$(QEMU_B),$(QEMU_SRCS),$(QEMU_LD),$(QEMU_ISR)))

# make size (no image budget: the emulated board has 4 MB). jump_invalid (selftest.c) calls an
# address where nothing executes: what runs next is the fault handler.
qemu_mps2_an386_FLASH_ORIGIN := 0x00000000
qemu_mps2_an386_FLASH_BYTES := 4194304
qemu_mps2_an386_IMAGE_BUDGET := 0
qemu_mps2_an386_ISR := TIMER0_IRQHandler
qemu_mps2_an386_ISR_EDGES := TIMER0_IRQHandler>pwm_task_run,jump_invalid>Fault_Handler,TIMER0_IRQHandler>bench_task,pwm_task_run>on_published,can_tx_poll>can_send_slcan,send_packet>xcp_send_slcan,xcp_port_init>xcp_board_locate,slcan_poll>xcp_port_rx,clock_now>samples_now,$(XCP_EDGES)
