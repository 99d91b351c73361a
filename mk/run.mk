# make run: the main job. Simulate a drive with the powertrain plant (the built-in profile, or
# CYCLE=FILE: a time_s,speed_mps CSV or an EPA *col.txt), replay the recording through the HAL
# stub and the fixed-point observer beside the double reference (replay --compare), and print
# both tables: fixed point vs double, and observer vs the plant's truth. The estimates (every
# EVERY-th sample) land in build/run/estimates.csv, the plots in build/run/report.html.
# make run-scenario: the same replay on a recording synthesised by inverting the observer's own
# model (build/host/scenario), so that the observer is checked against its own equations.
# make bench: replay --bench on the FTP-75 cold start (10.1 M samples at 20 kHz), synthesised
# once into build/bench/ftp75.bin. PARAMS=FILE applies to all three.
# The recording run and run-scenario replay is big (about 250 MB for the 299 s built-in
# profile) and nobody reads it: it is deleted once replay and report have read it, unless
# KEEP=1. It cannot go through a pipe: the binary writer patches its frame count at the end,
# and the CSV on stdout would carry the truth unquantised, so the error tables would change.
RUN_DIR   := $(BUILD)/run
BENCH_DIR := $(BUILD)/bench
FTP75     := $(SHARED)/cycles/ftp75_coldstart_0_505_mps.csv
CYCLE     ?=
PARAMS    ?=
EVERY     ?= 100
KEEP      ?= 0
# $(call run_drop,RECORDING): the last step of run and run-scenario.
run_drop   = $(if $(filter 1,$(KEEP)),,$(Q)rm -f $(1))
RUN_PARAMS = $(if $(PARAMS),--params $(PARAMS))
RUN_CYCLE  = $(if $(CYCLE),--cycle $(CYCLE),--builtin)
RUN_FROM   = $(if $(CYCLE),$(CYCLE),built-in profile)

# The replay step that run and run-scenario share: $(call run_replay,RECORDING).
define run_replay
	@$(if $(Q),echo "  REPLAY  $(1) -> $(RUN_DIR)/estimates.csv (every $(EVERY) samples)")
	$(Q)$(BUILD)/host/replay $(RUN_PARAMS) --in $(1) \
		--out $(RUN_DIR)/estimates.csv --every $(EVERY) --compare
endef

.PHONY: run run-scenario bench
run: $(BUILD)/host/plant $(BUILD)/host/replay $(BUILD)/host/report
	@mkdir -p $(RUN_DIR)
	@$(if $(Q),echo "  PLANT   $(RUN_FROM) -> $(RUN_DIR)/plant.bin")
	$(Q)$(BUILD)/host/plant $(RUN_PARAMS) $(RUN_CYCLE) --out $(RUN_DIR)/plant.bin
	$(call run_replay,$(RUN_DIR)/plant.bin)
	@$(if $(Q),echo "  REPORT  $(RUN_DIR)/plant.bin -> $(RUN_DIR)/report.html")
	$(Q)$(BUILD)/host/report $(RUN_PARAMS) --rec $(RUN_DIR)/plant.bin \
		--title "EV powertrain observer vs plant: $(if $(CYCLE),$(notdir $(CYCLE)),built-in profile)" \
		--out $(RUN_DIR)/report.html
	$(call run_drop,$(RUN_DIR)/plant.bin)

run-scenario: $(BUILD)/host/scenario $(BUILD)/host/replay
	@mkdir -p $(RUN_DIR)
	@$(if $(Q),echo "  SCEN    $(RUN_FROM) -> $(RUN_DIR)/profile.bin")
	$(Q)$(BUILD)/host/scenario $(RUN_PARAMS) $(RUN_CYCLE) --out $(RUN_DIR)/profile.bin
	$(call run_replay,$(RUN_DIR)/profile.bin)
	$(call run_drop,$(RUN_DIR)/profile.bin)

$(BENCH_DIR)/ftp75.bin: $(FTP75) $(BUILD)/host/scenario
	@mkdir -p $(@D)
	@$(if $(Q),echo "  SCEN    $(FTP75) -> $@")
	$(Q)$(BUILD)/host/scenario $(RUN_PARAMS) --cycle $(FTP75) --out $@

bench: $(BUILD)/host/replay $(BENCH_DIR)/ftp75.bin
	$(Q)$(BUILD)/host/replay $(RUN_PARAMS) --in $(BENCH_DIR)/ftp75.bin --bench
