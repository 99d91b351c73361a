# Fuzzing and soak (docs/faults.md, "Bad input").
#
#   make fuzz        every libFuzzer target for FUZZ_TIME seconds each (default 60), seeded from
#                    tests/fuzz/corpus/<target>/ (new inputs go to build/fuzz/corpus/, never into
#                    the committed seeds); prints executions and findings per target
#   make soak        SOAK_STEPS (default 10^8) observer + diag steps of random and extreme inputs
#                    under ASan + UBSan (tests/fuzz/soak.c); make test runs 10^6 of them
#   make fuzz-bins   just build the targets
#
# Targets are tests/fuzz/fuzz_NAME.c -> build/fuzz/NAME, linked with every firmware, host
# library and telemetry-frame object built by clang with -fsanitize=fuzzer-no-link,address,
# undefined. clang comes from Debian (packages clang and libclang-rt-14-dev); without it
# make test skips the short fuzz run (tests/sh/fuzz_short.sh, which builds the targets itself,
# so that a build failure is one failed test, not a stopped suite) and make fuzz says so.
FUZZ_CC    ?= clang
FUZZ_TIME  ?= 60
SOAK_STEPS ?= 100000000
FUZZ_SAN   := -fsanitize=address,undefined -fno-sanitize-recover=all
FUZZ_CFLAGS := $(STD) -g -O1 -fno-omit-frame-pointer $(WARN) $(INC) \
               -D_POSIX_C_SOURCE=200809L -MMD -MP $(FUZZ_SAN)
FUZZ_NAMES := $(sort $(patsubst tests/fuzz/fuzz_%.c,%,$(wildcard tests/fuzz/fuzz_*.c)))
FUZZ_BINS  := $(addprefix $(BUILD)/fuzz/,$(FUZZ_NAMES))
FUZZ_LIB_SRCS := $(FW_SRCS) $(FW_TASK_SRCS) $(FW_COMM_SRCS) $(HOSTLIB_SRCS)
FUZZ_LIB_OBJ  := $(patsubst %.c,$(BUILD)/fuzz/obj/%.o,$(FUZZ_LIB_SRCS))
# clang and its fuzzer runtime both present?
FUZZ_RT := $(wildcard $(shell $(FUZZ_CC) -print-resource-dir 2>/dev/null)/lib/linux/libclang_rt.fuzzer-x86_64.a)

$(BUILD)/fuzz/obj/%.o: %.c
	@mkdir -p $(@D)
	@$(if $(Q),echo "  CC fuzz $<")
	$(Q)$(FUZZ_CC) $(FUZZ_CFLAGS) -fsanitize=fuzzer-no-link -c $< -o $@
$(BUILD)/fuzz/libev.a: $(FUZZ_LIB_OBJ)
	$(Q)rm -f $@ && ar rcs $@ $^
$(FUZZ_BINS): $(BUILD)/fuzz/%: $(BUILD)/fuzz/obj/tests/fuzz/fuzz_%.o $(BUILD)/fuzz/libev.a
	@$(if $(Q),echo "  LD fuzz $@")
	$(Q)$(FUZZ_CC) $(FUZZ_SAN) -fsanitize=fuzzer $^ -o $@ -lm

$(BUILD)/san/soak: $(BUILD)/san/obj/tests/fuzz/soak.o $(BUILD)/san/libev.a
	@$(if $(Q),echo "  LD san  $@")
	$(Q)$(HOST_CC) $(SAN_FLAGS) $^ -o $@ $(HOST_LDLIBS)

.PHONY: fuzz fuzz-bins soak
ifneq ($(FUZZ_RT),)
fuzz-bins: $(FUZZ_BINS)
fuzz: $(FUZZ_BINS)
	$(Q)BUILD=$(BUILD) FUZZ_TIME=$(FUZZ_TIME) FUZZ_KEEP=1 sh tests/sh/fuzz_short.sh
else
fuzz-bins fuzz:
	@echo "fuzz: needs clang with libFuzzer (apt-get install clang libclang-rt-14-dev)"; false
endif

soak: $(BUILD)/san/soak
	$(Q)$(BUILD)/san/soak $(SOAK_STEPS)
