# Cross-board firmware targets (board rules are in board/<name>/board.mk, shared ones in
# board/common/firmware.mk). See board/README.md.
#   make BOARD=b            build/b/b.{elf,hex,bin,map}
#   make size               flash/RAM/stack budgets per board
#   make bench-target       instructions per call (observer, PWM task, background) under QEMU
#   make wcet               static bound of observer_step's longest path
#   make qemu-replay REC=f  the QEMU image against the host replay, bit for bit
#   make qemu-serve REC=f PORT=n  the QEMU image replaying f (then holding its last sample),
#                           its SLCAN UART on tcp 127.0.0.1:n, for an XCP master, until stopped
#   make flash / debug      OpenOCD / gdb on a real board (BOARD=nucleo_g474re)
.PHONY: firmware size bench-target wcet qemu-replay qemu-serve flash debug

ifneq ($(BOARD),)
ifeq ($(filter $(BOARD),$(BOARDS)),)
$(error BOARD=$(BOARD): no board/$(BOARD)/board.mk (boards: $(BOARDS)))
endif
all: firmware
firmware: $(BUILD)/$(BOARD)/$(BOARD).elf $(BUILD)/$(BOARD)/$(BOARD).hex $(BUILD)/$(BOARD)/$(BOARD).bin
endif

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

qemu-serve: $(QEMU_DIR)/qemu_mps2_an386.elf $(BUILD)/host/target
	@test -n "$(REC)" && test -n "$(PORT)" || { echo "usage: make qemu-serve REC=recording.{csv,bin} PORT=n [PARAMS=file]"; exit 2; }
	$(Q)$(QEMU_ENV) PORT=$(PORT) sh board/qemu_mps2_an386/run.sh serve $(REC) $(QEMU_DIR)/serve

# make bench-target: instructions per call of observer_step, pwm_task_run and bg_task_run, and
# of diag_step and the QEMU board's hook (on_published), the two other large parts of pwm_task_run
# (run.sh count: the m4count plugin of $(SHARED)/qemu, every call counted) on recordings made to
# hold the worst paths, each with 0.5 A RMS of current-sensor noise: a stress cycle (the PLL's
# start, standstill, launches and stops hard enough to reach the ADC rails, a run past the
# speed envelope and back) with two and with three currents, and the first 60 s of US06 (hard
# real driving) with three; and the same 60 s from the plant as a real drive with three currents,
# the inverter's voltages and the winding sensor (issue 22: the paths that read them). Beside
# the counts, make wcet's static bound of observer_step. BENCH_RECS=files for others.
TGT_BENCH_DIR := $(QEMU_DIR)/bench
BENCH_NOISE := --noise-a 0.5 --seed 3
BENCH_RECS ?= $(TGT_BENCH_DIR)/stress_2cur.bin $(TGT_BENCH_DIR)/stress_3cur.bin $(TGT_BENCH_DIR)/us06_60s_3cur.bin \
              $(TGT_BENCH_DIR)/us06_60s_volts.bin
$(TGT_BENCH_DIR)/stress_cycle.csv:
	@mkdir -p $(@D)
	$(Q)printf 'time_s,speed_mps\n0,0\n1,0\n3,14\n4,14\n6,0\n7,0\n17,50\n19,55\n20,55\n28,0\n29,0\n' >$@
$(TGT_BENCH_DIR)/us06_60s.csv: $(SHARED)/cycles/us06_mps.csv
	@mkdir -p $(@D)
	$(Q)awk -F, 'NR == 1 || $$1 + 0 <= 60' $< >$@
$(TGT_BENCH_DIR)/stress_2cur.bin: $(TGT_BENCH_DIR)/stress_cycle.csv $(BUILD)/host/scenario
	$(Q)$(BUILD)/host/scenario $(if $(PARAMS),--params $(PARAMS)) --cycle $< $(BENCH_NOISE) --out $@ 2>/dev/null
$(TGT_BENCH_DIR)/stress_3cur.bin: $(TGT_BENCH_DIR)/stress_cycle.csv $(BUILD)/host/scenario
	$(Q)$(BUILD)/host/scenario $(if $(PARAMS),--params $(PARAMS)) --cycle $< $(BENCH_NOISE) --three-phase --out $@ 2>/dev/null
$(TGT_BENCH_DIR)/us06_60s_3cur.bin: $(TGT_BENCH_DIR)/us06_60s.csv $(BUILD)/host/scenario
	$(Q)$(BUILD)/host/scenario $(if $(PARAMS),--params $(PARAMS)) --cycle $< $(BENCH_NOISE) --three-phase --out $@ 2>/dev/null
$(TGT_BENCH_DIR)/volts.params: host_sim/sim/real_drive.params
	$(Q){ cat $<; printf '\n[plant]\nthree_phase = 1\n\n[thermal]\nmodel = 1\n'; } >$@
$(TGT_BENCH_DIR)/us06_60s_volts.bin: $(TGT_BENCH_DIR)/us06_60s.csv $(TGT_BENCH_DIR)/volts.params $(BUILD)/host/plant
	$(Q)$(BUILD)/host/plant --params $(TGT_BENCH_DIR)/volts.params --cycle $< --out $@ 2>/dev/null
bench-target: $(QEMU_TOOLS) $(BENCH_RECS)
	$(Q)for r in $(BENCH_RECS); do \
	    d=$(TGT_BENCH_DIR)/$$(basename $$r .bin); \
	    $(QEMU_ENV) SHARED=$(SHARED) NM=$(TGT_NM) sh board/qemu_mps2_an386/run.sh count $$r $$d >$$d.log 2>&1 || { cat $$d.log; exit 1; }; \
	    if grep -q '^count: skipped' $$d.log; then cat $$d.log; exit 0; fi; \
	done; \
	$(TGT_OBJDUMP) -d --no-show-raw-insn $(QEMU_DIR)/qemu_mps2_an386.elf >$(TGT_BENCH_DIR)/image.dis; \
	bound=$$(python3 board/common/wcet.py $(TGT_BENCH_DIR)/image.dis observer_step | awk '{ print $$2 }'); \
	echo "bench-target: instructions per call (QEMU m4count plugin, every call counted; sync mode, nothing preempted)"; \
	printf '  %-16s %-14s %9s %6s %6s %6s  %s\n' recording function calls min median max "budget"; \
	for r in $(BENCH_RECS); do \
	    n=$$(basename $$r .bin); \
	    awk -v n=$$n '{ b = ""; \
	        if ($$1 == "observer_step") b = sprintf("+7 for the call: %d; <= 162 %s (goal 150)", $$5 + 7, $$5 + 7 <= 162 ? "met" : "NOT met"); \
	        if ($$1 == "pwm_task_run") b = sprintf("<= 400 %s", $$5 <= 400 ? "met" : "NOT met"); \
	        if ($$1 == "diag_step" || $$1 == "on_published") b = "(part of pwm_task_run)"; \
	        printf "  %-16s %-14s %9d %6d %6d %6d  %s\n", n, $$1, $$2, $$3, $$4, $$5, b }' $(TGT_BENCH_DIR)/$$n/counts; \
	done; \
	echo "  observer_step static bound (make wcet, longest path through the disassembly): $$bound, $$((bound + 7)) with the call"

# make wcet: the static bound of observer_step (board/common/wcet.py over the disassembly),
# beside the largest count make bench-target measured (if it ran).
wcet: $(QEMU_DIR)/qemu_mps2_an386.elf
	@mkdir -p $(TGT_BENCH_DIR)
	$(Q)$(TGT_OBJDUMP) -d --no-show-raw-insn $< >$(TGT_BENCH_DIR)/image.dis
	$(Q)python3 board/common/wcet.py $(TGT_BENCH_DIR)/image.dis observer_step
	$(Q)m=$$(cat $(TGT_BENCH_DIR)/*/counts 2>/dev/null | awk '$$1 == "observer_step" && $$5 > m { m = $$5 } END { print m + 0 }'); \
	if [ "$$m" -gt 0 ]; then echo "observer_step: $$m instructions measured at most (make bench-target, $(TGT_BENCH_DIR)/*/counts)"; \
	else echo "observer_step: no measurement yet (make bench-target)"; fi

# --- a real board: OpenOCD and gdb (board/README.md, "Flashing and debugging") ---------------
flash debug: FLASH_BOARD := $(or $(BOARD),nucleo_g474re)
flash debug: $(BUILD)/$(or $(BOARD),nucleo_g474re)/$(or $(BOARD),nucleo_g474re).elf
flash:
	$(if $($(FLASH_BOARD)_FLASH),$($(FLASH_BOARD)_FLASH),@echo "flash: $(FLASH_BOARD) has no flash recipe (it runs in qemu)"; exit 2)
debug:
	$(if $($(FLASH_BOARD)_DEBUG),$($(FLASH_BOARD)_DEBUG),@echo "debug: $(FLASH_BOARD) has no debug recipe"; exit 2)

# --- the portable core on other cores (tests/sh/target_build.sh) ----------------------------
# all of firmware/ (the core, its tasks, its packing) compiled warning-free for each, objects under build/core-<arch>/; core-size-<arch>
# prints their sizes (text, data, bss per object, then the total).
CORE_ARCHS := cortex-m0plus cortex-m7 rv32imac
core_cortex-m0plus_CC := $(TGT_PREFIX)gcc
core_cortex-m0plus_FLAGS := -mcpu=cortex-m0plus -mthumb -mfloat-abi=soft
core_cortex-m7_CC := $(TGT_PREFIX)gcc
core_cortex-m7_FLAGS := -mcpu=cortex-m7 -mthumb -mfloat-abi=hard -mfpu=fpv5-d16
core_rv32imac_CC := riscv64-unknown-elf-gcc
core_rv32imac_FLAGS := -march=rv32imac -mabi=ilp32 -nostdlib
CORE_CFLAGS = $(STD) -O2 $(WARN) $(FW_INC) -ffreestanding -ffunction-sections -fdata-sections \
              -fstack-usage -MMD -MP
define CORE_ARCH
$(BUILD)/core-$(1)/%.o: firmware/%.c
	@mkdir -p $$(@D)
	@$$(if $$(Q),echo "  CC $(1)  $$<")
	$$(Q)$$(core_$(1)_CC) $$(CORE_CFLAGS) $$(core_$(1)_FLAGS) -c $$< -o $$@
.PHONY: core-size-$(1)
core-size-$(1): $$(patsubst firmware/%.c,$(BUILD)/core-$(1)/%.o,$(FW_SRCS) $(FW_TASK_SRCS) $(FW_COMM_SRCS))
	@echo "core on $(1) ($$(core_$(1)_CC) $$(core_$(1)_FLAGS)):"
	@$$(subst gcc,size,$$(core_$(1)_CC)) -t $$^
endef
$(foreach a,$(CORE_ARCHS),$(eval $(call CORE_ARCH,$(a))))
