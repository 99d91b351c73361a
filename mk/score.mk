# make score: issue 9's target metrics (build/host/estscore) on every cycle of $(SHARED)/cycles
# (*_mps.csv) and the built-in profile, each driven under DRIVE's conditions (mk/run.mk: the real
# drive by default) and replayed with the same params file, as make run does (the observer's
# sections are the defaults there; its [estimator] says how the car's brakes blend), and on the
# slip event of make run-slip (SLIP, SLIP_CYCLE), one after the other: the plant's recording
# into build/score/NAME/plant.bin, replay's estimates every SCORE_EVERY samples (20: one row per
# background block) into estimates.csv, estscore's lines into score.txt, shown prefixed with the
# drive's name. The recording (about 1 MB per second driven) is removed after scoring unless
# KEEP=1.
SCORE_DIR   := $(BUILD)/score
SCORE_EVERY ?= 20
SCORE_TOOLS  = $(BUILD)/host/plant $(BUILD)/host/replay $(BUILD)/host/estscore

.PHONY: score
score: $(SCORE_TOOLS)
	$(Q)one() { \
		n=$$1; p=$$2; d=$(SCORE_DIR)/$$1; shift 2; mkdir -p $$d; echo "  SCORE   $$n -> $$d"; \
		$(BUILD)/host/plant $$p "$$@" --out $$d/plant.bin 2>$$d/plant.txt && \
		$(BUILD)/host/replay $$p --in $$d/plant.bin --out $$d/estimates.csv --every $(SCORE_EVERY) && \
		$(BUILD)/host/estscore $$p --rec $$d/plant.bin --est $$d/estimates.csv >$$d/score.txt || \
			{ echo "score: $$n failed (see $$d)"; return 1; }; \
		[ "$(KEEP)" = 1 ] || rm -f $$d/plant.bin; \
		sed "s|^|$$n: |" $$d/score.txt; \
	}; \
	one builtin "$(DRIVE_PARAMS)" --builtin || exit 1; \
	for c in $(sort $(wildcard $(SHARED)/cycles/*_mps.csv)); do \
		one $$(basename $$c .csv) "$(DRIVE_PARAMS)" --cycle $$c || exit 1; \
	done; \
	one slip_launch "--params $(SLIP)" --cycle $(SLIP_CYCLE)
