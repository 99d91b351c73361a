# make run: the main job. Simulate a drive with the powertrain plant (the built-in profile, or
# CYCLE=FILE: a time_s,speed_mps CSV or an EPA *col.txt) as a real drive: DRIVE (default
# host_sim/sim/real_drive.params: a car 15 % heavier than the observer's params say, the built-in
# +-5 % hills, friction brakes beyond 1.5 m/s^2 of regeneration, 0.5 A current noise; DRIVE= for
# the paper's world), replay the recording through the HAL stub and the fixed-point observer
# beside the double reference (replay --compare), and print both tables: fixed point vs double,
# and observer vs the plant's truth. The estimates (every EVERY-th sample) land in
# build/run/estimates.csv, the plots (with mass, grade and brake force when the estimates have
# them) in build/run/report.html. PARAMS=FILE replaces DRIVE.
# make run-slip: the same on a slip event, a launch on a low-mu patch (host_sim/sim/slip_launch
# params and launch_cycle.csv) -> build/run-slip/.
# make run-cycles: every cycle of $(SHARED)/cycles (*_mps.csv) under DRIVE's conditions, and
# the slip event, each into build/cycles/NAME/ (estimates.csv, report.html, plant.txt,
# replay.txt, report.txt; the recording is deleted unless KEEP=1), and the observer-vs-plant
# tables one after the other on stdout, each line prefixed with the drive's name.
# make run-scenario: the same replay on a recording synthesised by inverting the observer's own
# model (build/host/scenario), so that the observer is checked against its own equations.
# make bench: replay --bench on the FTP-75 cold start (10.1 M samples at 20 kHz), synthesised
# once into build/bench/ftp75.bin. PARAMS=FILE applies to run-scenario and bench.
# The recording run, run-slip and run-scenario replay is big (about 370 MB for the 299 s
# built-in profile with the real drive's truth) and nobody reads it: it is deleted once replay
# and report have read it, unless KEEP=1. It cannot go through a pipe: the binary writer
# patches its frame count at the end, and the CSV on stdout would carry the truth unquantised,
# so the error tables would change.
RUN_DIR   := $(BUILD)/run
SLIP_DIR  := $(BUILD)/run-slip
CYC_DIR   := $(BUILD)/cycles
BENCH_DIR := $(BUILD)/bench
FTP75     := $(SHARED)/cycles/ftp75_coldstart_0_505_mps.csv
CYCLE     ?=
PARAMS    ?=
DRIVE     ?= host_sim/sim/real_drive.params
SLIP      ?= host_sim/sim/slip_launch.params
SLIP_CYCLE ?= host_sim/sim/launch_cycle.csv
EVERY     ?= 100
KEEP      ?= 0
# $(call run_drop,RECORDING): the last step of run, run-slip and run-scenario.
run_drop   = $(if $(filter 1,$(KEEP)),,$(Q)rm -f $(1))
RUN_PARAMS   = $(if $(PARAMS),--params $(PARAMS))
DRIVE_PARAMS = $(if $(or $(PARAMS),$(DRIVE)),--params $(or $(PARAMS),$(DRIVE)))
RUN_CYCLE  = $(if $(CYCLE),--cycle $(CYCLE),--builtin)
RUN_FROM   = $(if $(CYCLE),$(CYCLE),built-in profile)
RUN_TOOLS  = $(BUILD)/host/plant $(BUILD)/host/replay $(BUILD)/host/report

# The replay step: $(call run_replay,PARAMS_OPTION,RECORDING,DIR).
define run_replay
	@$(if $(Q),echo "  REPLAY  $(2) -> $(3)/estimates.csv (every $(EVERY) samples)")
	$(Q)$(BUILD)/host/replay $(1) --in $(2) --out $(3)/estimates.csv --every $(EVERY) --compare
endef

# A plant drive, its replay and its report: $(call run_drive,PARAMS_OPTION,CYCLE_OPTION,DIR,TITLE).
define run_drive
	@mkdir -p $(3)
	@$(if $(Q),echo "  PLANT   $(2) -> $(3)/plant.bin")
	$(Q)$(BUILD)/host/plant $(1) $(2) --out $(3)/plant.bin
	$(call run_replay,$(1),$(3)/plant.bin,$(3))
	@$(if $(Q),echo "  REPORT  $(3)/plant.bin -> $(3)/report.html")
	$(Q)$(BUILD)/host/report $(1) --rec $(3)/plant.bin --est $(3)/estimates.csv \
		--title "$(4)" --out $(3)/report.html
	$(call run_drop,$(3)/plant.bin)
endef

.PHONY: run run-slip run-cycles run-scenario bench
run: $(RUN_TOOLS)
	$(call run_drive,$(DRIVE_PARAMS),$(RUN_CYCLE),$(RUN_DIR),EV powertrain observer vs plant: $(if $(CYCLE),$(notdir $(CYCLE)),built-in profile)$(if $(or $(PARAMS),$(DRIVE)), ($(notdir $(or $(PARAMS),$(DRIVE))))))

run-slip: $(RUN_TOOLS)
	$(call run_drive,--params $(SLIP),--cycle $(SLIP_CYCLE),$(SLIP_DIR),EV powertrain observer vs plant: a launch on a low-mu patch ($(notdir $(SLIP))))

# One cycle after the other, so that one 2-core machine is not oversubscribed, then the slip
# event; a failing drive stops the run with its name.
run-cycles: $(RUN_TOOLS)
	$(Q)one() { \
		n=$$1; d=$(CYC_DIR)/$$1; mkdir -p $$d; echo "  CYCLE   $$3 ($$2) -> $$d"; \
		$(BUILD)/host/plant $$2 --cycle $$3 --out $$d/plant.bin 2>$$d/plant.txt && \
		$(BUILD)/host/replay $$2 --in $$d/plant.bin --out $$d/estimates.csv \
			--every $(EVERY) --compare >$$d/replay.txt && \
		$(BUILD)/host/report $$2 --rec $$d/plant.bin --est $$d/estimates.csv \
			--title "EV powertrain observer vs plant: $$n" --out $$d/report.html >$$d/report.txt || \
			{ echo "run-cycles: $$n failed (see $$d)"; return 1; }; \
		[ "$(KEEP)" = 1 ] || rm -f $$d/plant.bin; \
		sed "s|^|$$n: |" $$d/report.txt; \
	}; \
	for c in $(sort $(wildcard $(SHARED)/cycles/*_mps.csv)); do \
		one $$(basename $$c .csv) "$(DRIVE_PARAMS)" $$c || exit 1; \
	done; \
	one slip_launch "--params $(SLIP)" $(SLIP_CYCLE)

run-scenario: $(BUILD)/host/scenario $(BUILD)/host/replay
	@mkdir -p $(RUN_DIR)
	@$(if $(Q),echo "  SCEN    $(RUN_FROM) -> $(RUN_DIR)/profile.bin")
	$(Q)$(BUILD)/host/scenario $(RUN_PARAMS) $(RUN_CYCLE) --out $(RUN_DIR)/profile.bin
	$(call run_replay,$(RUN_PARAMS),$(RUN_DIR)/profile.bin,$(RUN_DIR))
	$(call run_drop,$(RUN_DIR)/profile.bin)

$(BENCH_DIR)/ftp75.bin: $(FTP75) $(BUILD)/host/scenario
	@mkdir -p $(@D)
	@$(if $(Q),echo "  SCEN    $(FTP75) -> $@")
	$(Q)$(BUILD)/host/scenario $(RUN_PARAMS) --cycle $(FTP75) --out $@

bench: $(BUILD)/host/replay $(BENCH_DIR)/ftp75.bin
	$(Q)$(BUILD)/host/replay $(RUN_PARAMS) --in $(BENCH_DIR)/ftp75.bin --bench
