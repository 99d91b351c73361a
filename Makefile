# One non-recursive Makefile. Each area lists its own sources in a module.mk that this file
# includes; every object lands under build/<variant>/. Quiet unless V=1.
#
#   make            host tools under build/host/
#   make run        the main job (see README)
#   make test       every test, plain and under ASan/UBSan
#   make bench      replay throughput, fixed-point vs double reference
#   make BOARD=b    firmware for board/b (see board/*/board.mk)

.DEFAULT_GOAL := all
BUILD  ?= build
SHARED ?= ../shared
V      ?= 0
ifeq ($(V),1)
Q :=
else
Q := @
endif

# Warnings are errors on host and target alike (README, "Engineering standards").
WARN := -Wall -Wextra -Werror -Wconversion -Wsign-conversion -Wshadow -Wundef -Wdouble-promotion \
        -Wstrict-prototypes -Wmissing-prototypes -Wvla
STD  := -std=c99
# Headers are included by bare name, so each folder is on the include path. FW_INC is what the
# targets see: firmware/ (the core, its tasks, its CAN and telemetry packing) and the HAL
# contract, nothing of the host. host_sim/ is one folder per role (README, "Layout"), each with
# its module.mk; the host build sees those too.
FW_INC := -Ifirmware -Ifirmware/task -Ifirmware/comm -Ihal
HOST_SIM_DIRS := $(patsubst %/module.mk,%,$(sort $(wildcard host_sim/*/module.mk)))
INC  := $(FW_INC) $(addprefix -I,$(HOST_SIM_DIRS))

HOST_CC     ?= gcc
HOST_CFLAGS := $(STD) -O2 -g $(WARN) $(INC) -MMD -MP -D_POSIX_C_SOURCE=200809L
# firmware/ may not use floating point: on x86 gcc rejects any FP in these objects (in the
# san variant all of firmware/; in the plain one all but its LTO objects, below).
FW_HOST_FLAGS := -mgeneral-regs-only
SAN_FLAGS   := -O1 -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
HOST_LDLIBS := -lm
# Link-time optimisation of what a replay calls across files per sample (make bench): the host's
# HAL, the PWM and background tasks (firmware/task/), the recording readers (the API, binary,
# CSV, the sensor model that converts a physical CSV's columns) and cli_replay. LTO
# inlines those calls. Only these objects of the plain host build: the observer core stays out,
# so that its code is the one tested; the tasks go without -mgeneral-regs-only there (gcc does
# not inline a function of the full ISA into one without it: the HAL's reads into the task),
# the san variant checks them with it; the san variant is built without LTO.
HOST_LTO      := -flto=auto
HOST_LTO_SRCS  = $(FW_TASK_SRCS) host_sim/hal/hal_host.c host_sim/io/recording.c \
                 host_sim/io/rec_bin.c host_sim/io/rec_csv.c host_sim/io/sensing.c host_sim/tools/cli.c
# The plain host build is not position-independent: the per-sample code reaches the tasks'
# statics and the calibration across objects, which PIE does through the GOT (make bench: the
# whole PWM task 31.18, 30.92, 31.16 M/s against 29.88, 28.87, 29.70 as PIE, alternating runs;
# callgrind 1.6 % fewer instructions). The san variant stays PIE.
HOST_NOPIE    := -fno-pie
HOST_LDFLAGS   = -O2 -g -no-pie $(WARN) $(HOST_LTO)

# --- sources, filled in by the module.mk files ------------------------------------------------
FW_SRCS      :=   # firmware/*.c: the portable observer core, diagnosis and estimators
FW_TASK_SRCS :=   # firmware/task/: the PWM and background tasks every board runs
FW_COMM_SRCS :=   # firmware/comm/: CAN message and telemetry frame packing
HOSTLIB_SRCS :=   # host-only library code (the host's HAL, the host_sim library)
TOOLS        :=   # host tools: build/host/$(tool) from host_sim/tools/$(tool).c
TEST_SRCS    :=   # tests/*.c, linked into one runner
include $(sort $(wildcard firmware/module.mk tests/module.mk)) \
        $(addsuffix /module.mk,$(HOST_SIM_DIRS))

# --- host variants: "host" (plain, -O2) and "san" (ASan + UBSan) --------------------------------
HOST_OBJ = $(patsubst %.c,$(BUILD)/$(1)/obj/%.o,$(FW_SRCS) $(FW_TASK_SRCS) $(FW_COMM_SRCS) \
                                                $(HOSTLIB_SRCS))

$(BUILD)/host/obj/firmware/%.o: firmware/%.c
	@mkdir -p $(@D)
	@$(if $(Q),echo "  CC      $<")
	$(Q)$(HOST_CC) $(HOST_CFLAGS) $(HOST_NOPIE) $(if $(filter $<,$(HOST_LTO_SRCS)),$(HOST_LTO),$(FW_HOST_FLAGS)) -c $< -o $@
$(BUILD)/host/obj/%.o: %.c
	@mkdir -p $(@D)
	@$(if $(Q),echo "  CC      $<")
	$(Q)$(HOST_CC) $(HOST_CFLAGS) $(HOST_NOPIE) $(if $(filter $<,$(HOST_LTO_SRCS)),$(HOST_LTO)) -c $< -o $@
$(BUILD)/san/obj/firmware/%.o: firmware/%.c
	@mkdir -p $(@D)
	@$(if $(Q),echo "  CC san  $<")
	$(Q)$(HOST_CC) $(HOST_CFLAGS) $(FW_HOST_FLAGS) $(SAN_FLAGS) -c $< -o $@
$(BUILD)/san/obj/%.o: %.c
	@mkdir -p $(@D)
	@$(if $(Q),echo "  CC san  $<")
	$(Q)$(HOST_CC) $(HOST_CFLAGS) $(SAN_FLAGS) -c $< -o $@

$(BUILD)/host/libev.a: $(call HOST_OBJ,host)
	$(Q)rm -f $@ && ar rcs $@ $^
$(BUILD)/san/libev.a: $(call HOST_OBJ,san)
	$(Q)rm -f $@ && ar rcs $@ $^

# A static pattern rule: its objects are named targets, not intermediates make would delete.
HOST_TOOLS := $(addprefix $(BUILD)/host/,$(TOOLS))
$(HOST_TOOLS): $(BUILD)/host/%: $(BUILD)/host/obj/host_sim/tools/%.o $(BUILD)/host/libev.a
	@$(if $(Q),echo "  LD      $@")
	$(Q)$(HOST_CC) $(HOST_LDFLAGS) $^ -o $@ $(HOST_LDLIBS)

# The test runner: every TEST(name) in tests/*.c is found by grep, so adding a test is adding it.
$(BUILD)/gen/test_list.h: $(TEST_SRCS)
	@mkdir -p $(@D)
	$(Q)grep -h '^TEST(' $(TEST_SRCS) | sed 's/^TEST(\([A-Za-z0-9_]*\)).*/T(\1)/' > $@.tmp && mv $@.tmp $@
TEST_OBJ = $(patsubst %.c,$(BUILD)/$(1)/obj/%.o,$(TEST_SRCS))
$(BUILD)/host/obj/tests/main.o $(BUILD)/san/obj/tests/main.o: $(BUILD)/gen/test_list.h
$(BUILD)/host/obj/tests/%.o: HOST_CFLAGS += -I$(BUILD)/gen -Itests
$(BUILD)/san/obj/tests/%.o: HOST_CFLAGS += -I$(BUILD)/gen -Itests
$(BUILD)/host/unit_tests: $(call TEST_OBJ,host) $(BUILD)/host/libev.a
	$(Q)$(HOST_CC) $(HOST_LDFLAGS) $^ -o $@ $(HOST_LDLIBS)
$(BUILD)/san/unit_tests: $(call TEST_OBJ,san) $(BUILD)/san/libev.a
	$(Q)$(HOST_CC) $(SAN_FLAGS) $^ -o $@ $(HOST_LDLIBS)

all: $(HOST_TOOLS)

# --- boards and other targets, each in its own fragment ---------------------------------------
include $(sort $(wildcard board/*/board.mk mk/*.mk))

.PHONY: all test clean
test: $(HOST_TOOLS) $(BUILD)/host/unit_tests $(BUILD)/san/unit_tests
	$(Q)BUILD=$(BUILD) SHARED=$(SHARED) sh tests/run.sh

clean:
	rm -rf $(BUILD)

-include $(shell find $(BUILD) -name '*.d' 2>/dev/null)
