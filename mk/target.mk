# Cross-board firmware targets (board rules are in board/<name>/board.mk, shared ones in
# board/common/firmware.mk). See board/README.md.
#   make BOARD=b            build/b/b.{elf,hex,bin,map}
#   make size               flash/RAM/stack budgets per board
#   make bench-target       instructions per observer step under QEMU
#   make qemu-replay REC=f  the QEMU image against the host replay, bit for bit
#   make flash / debug      OpenOCD / gdb on a real board (BOARD=nucleo_g474re)
.PHONY: firmware size bench-target qemu-replay flash debug

ifneq ($(BOARD),)
ifeq ($(filter $(BOARD),$(BOARDS)),)
$(error BOARD=$(BOARD): no board/$(BOARD)/board.mk (boards: $(BOARDS)))
endif
all: firmware
firmware: $(BUILD)/$(BOARD)/$(BOARD).elf $(BUILD)/$(BOARD)/$(BOARD).hex $(BUILD)/$(BOARD)/$(BOARD).bin
endif

# The host library also holds the boards' telemetry frame code (board/common/frame.c), which
# the decoder and the test encoder share with the firmware (the libev.a recipes archive $^).
$(BUILD)/host/libev.a: $(BUILD)/host/obj/board/common/frame.o $(BUILD)/host/obj/board/common/can_msg.o
$(BUILD)/san/libev.a: $(BUILD)/san/obj/board/common/frame.o $(BUILD)/san/obj/board/common/can_msg.o
# The CAN packing (board/common/can_msg.c) runs on the targets: no floating point, as firmware/.
$(BUILD)/host/obj/board/common/can_msg.o $(BUILD)/san/obj/board/common/can_msg.o: HOST_CFLAGS += $(FW_HOST_FLAGS)

# --- make size: every board's main image against the budgets (board/common/size.sh) ---------
SIZE_ENV = OBJDUMP=$(TGT_OBJDUMP) NM=$(TGT_NM) CC=$(TGT_CC) ISR_STACK_MAX=$(ISR_STACK_MAX) \
           CFLAGS="$(filter-out -MMD -MP -fstack-usage,$(TGT_CFLAGS))"
size: $(foreach b,$(BOARDS),$(BUILD)/$(b)/$(b).elf)
	@rc=0; $(foreach b,$(BOARDS),$(SIZE_ENV) sh board/common/size.sh $(b) $(BUILD)/$(b)/$(b).elf \
	    $($(b)_FLASH_ORIGIN) $($(b)_FLASH_BYTES) $($(b)_IMAGE_BUDGET) $($(b)_ISR) \
	    '$($(b)_ISR_EDGES)' || rc=1;) exit $$rc

# --- QEMU: replay and bench (board/qemu_mps2_an386/run.sh) -----------------------------------
QEMU ?= qemu-system-arm
QEMU_DIR := $(BUILD)/qemu_mps2_an386
QEMU_TOOLS := $(QEMU_DIR)/qemu_mps2_an386.elf $(BUILD)/host/target $(BUILD)/host/decode \
              $(BUILD)/host/replay $(BUILD)/host/scenario
QEMU_ENV = BUILD=$(BUILD) PARAMS=$(PARAMS) QEMU=$(QEMU) OBJDUMP=$(TGT_OBJDUMP)

qemu-replay: $(QEMU_TOOLS)
	@test -n "$(REC)" || { echo "usage: make qemu-replay REC=recording.{csv,bin} [PARAMS=file]"; exit 2; }
	$(Q)$(QEMU_ENV) sh board/qemu_mps2_an386/run.sh replay $(REC) $(QEMU_DIR)/replay

# The FTP-75 cold start (505 s) at pwm_hz, made by the scenario tool; BENCH_REC=file for another.
BENCH_CYCLE ?= $(SHARED)/cycles/ftp75_coldstart_0_505_mps.csv
BENCH_REC ?= $(QEMU_DIR)/bench/ftp75_coldstart.bin
$(QEMU_DIR)/bench/ftp75_coldstart.bin: $(BENCH_CYCLE) $(BUILD)/host/scenario
	@mkdir -p $(@D)
	$(Q)$(BUILD)/host/scenario $(if $(PARAMS),--params $(PARAMS)) --cycle $(BENCH_CYCLE) --out $@
bench-target: $(QEMU_TOOLS) $(BENCH_REC)
	$(Q)$(QEMU_ENV) sh board/qemu_mps2_an386/run.sh bench $(BENCH_REC) $(QEMU_DIR)/bench

# --- a real board: OpenOCD and gdb (board/README.md, "Flashing and debugging") ---------------
flash debug: FLASH_BOARD := $(or $(BOARD),nucleo_g474re)
flash debug: $(BUILD)/$(or $(BOARD),nucleo_g474re)/$(or $(BOARD),nucleo_g474re).elf
flash:
	$(if $($(FLASH_BOARD)_FLASH),$($(FLASH_BOARD)_FLASH),@echo "flash: $(FLASH_BOARD) has no flash recipe (it runs in qemu)"; exit 2)
debug:
	$(if $($(FLASH_BOARD)_DEBUG),$($(FLASH_BOARD)_DEBUG),@echo "debug: $(FLASH_BOARD) has no debug recipe"; exit 2)

# --- the portable core on other cores (tests/sh/target_build.sh) ----------------------------
# firmware/*.c compiled warning-free for each, objects under build/core-<arch>/; core-size-<arch>
# prints their sizes (text, data, bss per object, then the total).
CORE_ARCHS := cortex-m0plus cortex-m7 rv32imac
core_cortex-m0plus_CC := $(TGT_PREFIX)gcc
core_cortex-m0plus_FLAGS := -mcpu=cortex-m0plus -mthumb -mfloat-abi=soft
core_cortex-m7_CC := $(TGT_PREFIX)gcc
core_cortex-m7_FLAGS := -mcpu=cortex-m7 -mthumb -mfloat-abi=hard -mfpu=fpv5-d16
core_rv32imac_CC := riscv64-unknown-elf-gcc
core_rv32imac_FLAGS := -march=rv32imac -mabi=ilp32 -nostdlib
CORE_CFLAGS = $(STD) -O2 $(WARN) $(INC) -ffreestanding -ffunction-sections -fdata-sections \
              -fstack-usage -MMD -MP
define CORE_ARCH
$(BUILD)/core-$(1)/%.o: firmware/%.c
	@mkdir -p $$(@D)
	@$$(if $$(Q),echo "  CC $(1)  $$<")
	$$(Q)$$(core_$(1)_CC) $$(CORE_CFLAGS) $$(core_$(1)_FLAGS) -c $$< -o $$@
.PHONY: core-size-$(1)
core-size-$(1): $$(patsubst firmware/%.c,$(BUILD)/core-$(1)/%.o,$(FW_SRCS))
	@echo "core on $(1) ($$(core_$(1)_CC) $$(core_$(1)_FLAGS)):"
	@$$(subst gcc,size,$$(core_$(1)_CC)) -t $$^
endef
$(foreach a,$(CORE_ARCHS),$(eval $(call CORE_ARCH,$(a))))
