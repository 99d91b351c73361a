# make run: the main job. Synthesise a drive with scenario (the built-in profile, or
# CYCLE=FILE: a time_s,speed_mps CSV or an EPA *col.txt), replay it through the HAL stub and
# the fixed-point observer beside the double reference (replay --compare), print the error
# table and keep the estimates (every EVERY-th sample) in build/run/estimates.csv.
# make bench: replay --bench on the FTP-75 cold start (10.1 M samples at 20 kHz), synthesised
# once into build/bench/ftp75.bin. PARAMS=FILE applies to both.
RUN_DIR   := $(BUILD)/run
BENCH_DIR := $(BUILD)/bench
FTP75     := $(SHARED)/cycles/ftp75_coldstart_0_505_mps.csv
CYCLE     ?=
PARAMS    ?=
EVERY     ?= 100
RUN_PARAMS = $(if $(PARAMS),--params $(PARAMS))

.PHONY: run bench
run: $(BUILD)/host/scenario $(BUILD)/host/replay
	@mkdir -p $(RUN_DIR)
	@$(if $(Q),echo "  SCEN    $(if $(CYCLE),$(CYCLE),built-in profile) -> $(RUN_DIR)/profile.bin")
	$(Q)$(BUILD)/host/scenario $(RUN_PARAMS) $(if $(CYCLE),--cycle $(CYCLE),--builtin) \
		--out $(RUN_DIR)/profile.bin
	@$(if $(Q),echo "  REPLAY  $(RUN_DIR)/profile.bin -> $(RUN_DIR)/estimates.csv (every $(EVERY) samples)")
	$(Q)$(BUILD)/host/replay $(RUN_PARAMS) --in $(RUN_DIR)/profile.bin \
		--out $(RUN_DIR)/estimates.csv --every $(EVERY) --compare

$(BENCH_DIR)/ftp75.bin: $(FTP75) $(BUILD)/host/scenario
	@mkdir -p $(@D)
	@$(if $(Q),echo "  SCEN    $(FTP75) -> $@")
	$(Q)$(BUILD)/host/scenario $(RUN_PARAMS) --cycle $(FTP75) --out $@

bench: $(BUILD)/host/replay $(BENCH_DIR)/ftp75.bin
	$(Q)$(BUILD)/host/replay $(RUN_PARAMS) --in $(BENCH_DIR)/ftp75.bin --bench
