# make faults: detection latency of every injected fault and false alarms over every drive
# cycle in $(SHARED)/cycles (build/host/faults, host_sim/tools/faults.c; docs/faults.md shows
# the tables). FAULTS_ARGS passes options, e.g. FAULTS_ARGS="--noise-a 2 --per-cycle 8".
# About two minutes on one core at the defaults; make test runs a short version
# (tests/test_diag.c: two cycles, 60 s each, and one injection of each fault).
FAULTS_ARGS ?=
.PHONY: faults
faults: $(BUILD)/host/faults
	$(Q)$(BUILD)/host/faults --cycles $(SHARED)/cycles $(FAULTS_ARGS)
