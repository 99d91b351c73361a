# NUCLEO-G474RE (STM32G474RE, Cortex-M4F, 170 MHz). See board/README.md.
#   make BOARD=nucleo_g474re     build/nucleo_g474re/nucleo_g474re.{elf,hex,bin,map}
#   make flash BOARD=nucleo_g474re / make debug BOARD=nucleo_g474re   (OpenOCD, gdb)
include board/common/firmware.mk

BOARDS += nucleo_g474re
G474_B := nucleo_g474re
# The angle sensor behind hal_angle_read(): encoder (TIM4 with index) or an RDC driver
# (board/nucleo_g474re/angle_$(ANGLE).c).
ANGLE ?= encoder
G474_ISR := board/nucleo_g474re/hal_g474.c board/nucleo_g474re/main.c \
            board/nucleo_g474re/angle_$(ANGLE).c
G474_SRCS := board/common/startup.c board/common/libc_min.c board/nucleo_g474re/fdcan.c \
             board/common/xcp_port.c \
             board/nucleo_g474re/vectors.c board/nucleo_g474re/clock.c \
             $(G474_ISR) $(FW_SRCS) $(FW_TASK_SRCS) $(FW_COMM_SRCS)
nucleo_g474re_CFLAGS :=

$(eval $(call FW_BOARD,$(G474_B)))
$(eval $(call FW_IMAGE,$(G474_B),$(G474_B),$(G474_SRCS),linker/nucleo_g474re.ld,$(G474_ISR)))

# OpenOCD's board file for the NUCLEO-G4 boards (ST-LINK V3E, SWD), and gdb.
OPENOCD ?= openocd
OPENOCD_CFG ?= board/st_nucleo_g4.cfg
GDB ?= gdb-multiarch
nucleo_g474re_FLASH = $(OPENOCD) -f $(OPENOCD_CFG) \
    -c "program $(BUILD)/$(G474_B)/$(G474_B).elf verify reset exit"
nucleo_g474re_DEBUG = $(OPENOCD) -f $(OPENOCD_CFG) >$(BUILD)/$(G474_B)/openocd.log 2>&1 & \
    $(GDB) -q -ex "target extended-remote :3333" -ex "monitor reset halt" -ex "load" \
        -ex "break main" $(BUILD)/$(G474_B)/$(G474_B).elf; kill $$!

# make size: flash as the linker script has it, the budget of the issue, the interrupt and its
# indirect calls (the registered task, the task's hook).
nucleo_g474re_FLASH_ORIGIN := 0x08000000
nucleo_g474re_FLASH_BYTES := 524288
# 40 KB since the flux map (issue 22: the calibration's table, obs_fmap_t, 2 188 B, and its
# evaluation, 32 736 B in all); 32 KB before it, 24 KB (issue 4) until the XCP slave (issue
# 21: xcp.o 4 064 B of code and constants, board/common/xcp_port.o 1 156 B, FDCAN receive
# about 300 B, 29 524 B in all). The part has 512 KB.
nucleo_g474re_IMAGE_BUDGET := 40960
nucleo_g474re_ISR := ADC1_2_IRQHandler
nucleo_g474re_ISR_EDGES := ADC1_2_IRQHandler>pwm_task_run,pwm_task_run>publish,can_tx_poll>fdcan_send,send_packet>fdcan_send_len,clock_now>samples_now,$(XCP_EDGES)
