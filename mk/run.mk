# make run: the main job. Simulate a drive with the powertrain plant (the built-in profile, or
# CYCLE=FILE: a time_s,speed_mps CSV or an EPA *col.txt) as a real drive: DRIVE (default
# host_sim/sim/real_drive.params: a car 15 % heavier than the observer's params say, the built-in
# +-5 % hills, friction brakes beyond 1.5 m/s^2 of regeneration, 0.5 A current noise; DRIVE= for
# the paper's world), replay the recording through the HAL stub and the fixed-point observer
# beside the double reference (replay --compare), and report it against the plant's truth.
# It prints one screen (build/run/summary.txt, about 26 lines): the title; the car (its true
# mass, and the payload the observer's params do not know); the drive (length, top speed, how
# closely the plant tracked the cycle, SOC); every key the params file sets (the conditions:
# payload, hills, brakes, noise); the estimators against the truth as build/host/estscore
# scores them (issue 9's targets, each PASS/FAIL, on the estimates rows: the make score
# metrics); the fixed point against the double reference (worst %FS of the signals the
# reference computes, target 0.01 %FS); and where the files are. Every table (the plant's
# summary, replay's compare tables, report's paper table, real-drive table and estscore's
# lines) goes to build/run/report.txt. The estimates (every EVERY-th sample) land in
# build/run/estimates.csv, the plots (with mass, grade and brake force when the estimates have
# them) in build/run/report.html. PARAMS=FILE replaces DRIVE.
# make run-slip: the same on a slip event, a launch on a low-mu patch (host_sim/sim/slip_launch
# params and launch_cycle.csv) -> build/run-slip/.
# make run-cycles: every cycle of $(SHARED)/cycles (*_mps.csv) under DRIVE's conditions, and
# the slip event, each into build/cycles/NAME/ (estimates.csv, report.html, plant.txt,
# replay.txt, report.txt, summary.txt), and their summaries one after the other on stdout, each
# line prefixed with the drive's name.
# make run-scenario: the same replay on a recording synthesised by inverting the observer's own
# model (build/host/scenario), so that the observer is checked against its own equations; it
# has no truth to report against and prints replay's compare tables.
# make bench: replay --bench on the FTP-75 cold start (10.1 M samples at 20 kHz), synthesised
# once into build/bench/ftp75.bin. PARAMS=FILE applies to run-scenario and bench.
# The recording run, run-slip, run-cycles and run-scenario replay is big (about 310 MB for the
# 299 s built-in profile with the real drive's truth) and nobody reads it, so it is not written:
# the plant (or scenario) streams it through a pipe to replay and, run again, to report
# (mk/drive.sh says why twice; the plant is deterministic). KEEP=1 writes it once to DIR/plant.bin
# (run-scenario: profile.bin), which replay and report then read. Each drive also leaves the logs
# plant.txt (run-scenario: scenario.txt) and replay.txt in its folder (mk/drive.sh).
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
RUN_PARAMS   = $(if $(PARAMS),--params $(PARAMS))
DRIVE_PARAMS = $(if $(or $(PARAMS),$(DRIVE)),--params $(or $(PARAMS),$(DRIVE)))
RUN_CYCLE  = $(if $(CYCLE),--cycle $(CYCLE),--builtin)
RUN_FROM   = $(if $(CYCLE),$(CYCLE),built-in profile)
RUN_TOOLS  = $(BUILD)/host/plant $(BUILD)/host/replay $(BUILD)/host/report
RUN_TITLE  = EV powertrain observer vs plant:

# One drive: $(call run_drive,REC,TITLE,PARAMS_OPTION,PRODUCER OPTIONS...); no TITLE, no report.
run_drive = BUILD=$(BUILD) EVERY=$(EVERY) KEEP=$(KEEP) sh mk/drive.sh $(1) "$(2)" "$(3)" $(4)

.PHONY: run run-slip run-cycles run-scenario bench
run: $(RUN_TOOLS)
	@$(if $(Q),echo "  DRIVE   $(RUN_FROM) -> $(RUN_DIR)/estimates.csv and report.html (every $(EVERY) samples)")
	$(Q)$(call run_drive,$(RUN_DIR)/plant.bin,$(RUN_TITLE) $(if $(CYCLE),$(notdir $(CYCLE)),built-in profile)$(if $(or $(PARAMS),$(DRIVE)), ($(notdir $(or $(PARAMS),$(DRIVE))))),$(DRIVE_PARAMS),plant $(RUN_CYCLE))

run-slip: $(RUN_TOOLS)
	@$(if $(Q),echo "  DRIVE   $(SLIP_CYCLE) -> $(SLIP_DIR)/estimates.csv and report.html (every $(EVERY) samples)")
	$(Q)$(call run_drive,$(SLIP_DIR)/plant.bin,$(RUN_TITLE) a launch on a low-mu patch ($(notdir $(SLIP))),--params $(SLIP),plant --cycle $(SLIP_CYCLE))

# One cycle after the other, so that one 2-core machine is not oversubscribed, then the slip
# event; a failing drive stops the run with its name.
run-cycles: $(RUN_TOOLS)
	$(Q)one() { \
		n=$$1; d=$(CYC_DIR)/$$1; echo "  CYCLE   $$3 ($$2) -> $$d"; \
		QUIET=1 $(call run_drive,$$d/plant.bin,$(RUN_TITLE) $$n,$$2,plant --cycle $$3) || \
			{ echo "run-cycles: $$n failed (see $$d)"; return 1; }; \
		sed "s|^|$$n: |" $$d/summary.txt; \
	}; \
	for c in $(sort $(wildcard $(SHARED)/cycles/*_mps.csv)); do \
		one $$(basename $$c .csv) "$(DRIVE_PARAMS)" $$c || exit 1; \
	done; \
	one slip_launch "--params $(SLIP)" $(SLIP_CYCLE)

run-scenario: $(BUILD)/host/scenario $(BUILD)/host/replay
	@$(if $(Q),echo "  SCEN    $(RUN_FROM) -> $(RUN_DIR)/estimates.csv (every $(EVERY) samples)")
	$(Q)$(call run_drive,$(RUN_DIR)/profile.bin,,$(RUN_PARAMS),scenario $(RUN_CYCLE))

$(BENCH_DIR)/ftp75.bin: $(FTP75) $(BUILD)/host/scenario
	@mkdir -p $(@D)
	@$(if $(Q),echo "  SCEN    $(FTP75) -> $@")
	$(Q)$(BUILD)/host/scenario $(RUN_PARAMS) --cycle $(FTP75) --out $@

bench: $(BUILD)/host/replay $(BENCH_DIR)/ftp75.bin
	$(Q)$(BUILD)/host/replay $(RUN_PARAMS) --in $(BENCH_DIR)/ftp75.bin --bench
