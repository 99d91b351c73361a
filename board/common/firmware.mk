# Rules shared by every board: the cross toolchain, the target flags and FW_IMAGE, which turns a
# list of sources into build/<board>/<image>.{elf,hex,bin,map} plus the objects' .su files.
# Included by each board/<name>/board.mk (this file is not matched by the top Makefile's
# board/*/board.mk wildcard; the guard makes a second include a no-op).
ifndef FIRMWARE_MK_INCLUDED
FIRMWARE_MK_INCLUDED := 1

TGT_PREFIX  ?= arm-none-eabi-
TGT_CC      := $(TGT_PREFIX)gcc
TGT_OBJCOPY := $(TGT_PREFIX)objcopy
TGT_OBJDUMP := $(TGT_PREFIX)objdump
TGT_NM      := $(TGT_PREFIX)nm

# Both boards are Cortex-M4F. The core is integer-only; the FPU is enabled at reset anyway so
# that a board may use it (and -mfloat-abi=hard picks the matching libgcc).
M4_FLAGS   := -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16
TGT_CFLAGS := $(STD) -O2 -g $(WARN) $(FW_INC) -Iboard/common $(M4_FLAGS) -MMD -MP \
              -ffreestanding -ffunction-sections -fdata-sections -fstack-usage -fno-common
# The PWM interrupt's stack budget (software frames, the whole call chain; the exception entry's
# hardware frame comes on top). No single frame on its path may exceed it (gcc checks each
# function, -Wstack-usage); the chain is checked by board/common/stack.awk (make size).
ISR_STACK_MAX := 128
ISR_FRAME_MAX ?= $(ISR_STACK_MAX)
ISR_CFLAGS    := -Wstack-usage=$(ISR_FRAME_MAX)
# observer_step's budget is in instructions: gcc's scheduling before register allocation only
# adds register copies to its straight path (3 to 4 per call, docs/experiments.md), and an
# in-order Cortex-M4 has little to gain from it.
OBS_CFLAGS    := -fno-schedule-insns
# The estimators run once a block in the background, with most of the 1 ms free (board/README.md),
# and are the image's largest object: sized, not timed, so that the G474 image stays within its
# 24 KB (make size; -O2 put it 16 B over once the batch start came in).
BG_CFLAGS     := -Os
# No libc: the few routines gcc may call are board/common/libc_min.c (kept from being turned
# back into calls to themselves); libgcc for the rest.
$(BUILD)/%/obj/board/common/libc_min.o: TGT_EXTRA := -fno-tree-loop-distribute-patterns
TGT_LDFLAGS := $(M4_FLAGS) -nostdlib -nostartfiles -Wl,--gc-sections -Wl,--fatal-warnings
TGT_LDLIBS  := -lgcc

# The board-independent sources on the interrupt's path in every image that runs the observer.
FW_ISR_SRCS  := $(FW_SRCS) $(FW_TASK_SRCS)

# The XCP slave's indirect calls (firmware/comm/xcp.c's command table and xcp_config_t's
# callbacks, firmware/comm/xcp_port.c's), for board/common/stack.awk (make size): every board
# with the slave adds them to its edges, with its own frame sender.
XCP_CMDS := cmd_connect cmd_disconnect cmd_get_status cmd_synch cmd_get_comm_mode_info cmd_get_id cmd_set_mta cmd_upload cmd_short_upload \
            cmd_build_checksum cmd_download cmd_short_download cmd_set_cal_page cmd_get_cal_page cmd_get_daq_processor_info cmd_get_daq_resolution_info cmd_get_daq_event_info cmd_free_daq \
            cmd_alloc_daq cmd_alloc_odt cmd_alloc_odt_entry cmd_set_daq_ptr cmd_write_daq cmd_set_daq_list_mode cmd_start_stop_daq_list cmd_start_stop_synch cmd_get_daq_clock
XCP_COMMA := ,
XCP_SPACE := $(XCP_EMPTY) $(XCP_EMPTY)
XCP_EDGES := $(subst $(XCP_SPACE),$(XCP_COMMA),$(strip $(addprefix xcp_command>,$(XCP_CMDS)) \
             cmd_set_cal_page>cal_select mta_write>cal_commit cmd_get_daq_clock>clock_now))


# The calibration, from the calibration compiler: defaults, or PARAMS=file.
PARAMS ?=
CALIB_TOOL := $(BUILD)/host/calib

.PHONY: FORCE
FORCE:

# $(call FW_BOARD,board): the per-board object rule and the generated calibration.
define FW_BOARD
$(BUILD)/$(1)/obj/%.o: %.c
	@mkdir -p $$(@D)
	@$$(if $$(Q),echo "  CC $(1)  $$<")
	$$(Q)$$(TGT_CC) $$(TGT_CFLAGS) $$($(1)_CFLAGS) $$(TGT_EXTRA) $$(if $$(filter firmware/observer.c,$$<),$$(OBS_CFLAGS)) $$(if $$(filter firmware/est%.c,$$<),$$(BG_CFLAGS)) -c $$< -o $$@

# Rebuild the calibration when PARAMS names another file (calib.args holds the name).
$(BUILD)/$(1)/gen/calib.args: FORCE
	@mkdir -p $$(@D)
	@echo '$$(PARAMS)' > $$@.tmp && { cmp -s $$@.tmp $$@ || mv $$@.tmp $$@; } && rm -f $$@.tmp
$(BUILD)/$(1)/gen/calib.c: $(CALIB_TOOL) $(BUILD)/$(1)/gen/calib.args $$(PARAMS)
	@$$(if $$(Q),echo "  CALIB   $$@")
	$$(Q)$(CALIB_TOOL) $$(if $$(PARAMS),--params $$(PARAMS)) --out-c $$@ > /dev/null
$(BUILD)/$(1)/obj/gen/calib.o: $(BUILD)/$(1)/gen/calib.c
	@mkdir -p $$(@D)
	@$$(if $$(Q),echo "  CC $(1)  $$<")
	$$(Q)$$(TGT_CC) $$(TGT_CFLAGS) $$($(1)_CFLAGS) -c $$< -o $$@
endef

# $(call FW_IMAGE,board,image,sources,linker script,isr sources)
# FW_IMAGES and <board>_<image>_SRCS record each image's sources for the lint (make lint-images).
# Objects of sources on the interrupt path (FW_ISR_SRCS plus the board's) get ISR_CFLAGS.
# An image whose sources include $(FW_SRCS) also links the generated calibration.
define FW_IMAGE
FW_IMAGES += $(1)/$(2)
$(1)_$(2)_SRCS := $(3)
$(1)_$(2)_OBJS := $$(patsubst %.c,$(BUILD)/$(1)/obj/%.o,$(3)) \
                  $$(if $$(filter $$(FW_SRCS),$(3)),$(BUILD)/$(1)/obj/gen/calib.o)
$$(patsubst %.c,$(BUILD)/$(1)/obj/%.o,$$(filter $$(FW_ISR_SRCS) $(5),$(3))): TGT_EXTRA := $$(ISR_CFLAGS)
$(BUILD)/$(1)/$(2).elf: $$($(1)_$(2)_OBJS) $(4)
	@$$(if $$(Q),echo "  LD $(1)  $$@")
	$$(Q)$$(TGT_CC) $$(TGT_LDFLAGS) -T $(4) -Wl,-Map=$(BUILD)/$(1)/$(2).map \
	    $$($(1)_$(2)_OBJS) $$(TGT_LDLIBS) -o $$@
$(BUILD)/$(1)/$(2).hex: $(BUILD)/$(1)/$(2).elf
	$$(Q)$$(TGT_OBJCOPY) -O ihex $$< $$@
$(BUILD)/$(1)/$(2).bin: $(BUILD)/$(1)/$(2).elf
	$$(Q)$$(TGT_OBJCOPY) -O binary $$< $$@
endef

endif
