# make paper: the paper's section 3.3 on the plant simulation (docs/paper.md). Simulates the
# cycle (default: the FTP-75 cold start, 505 s) at pwm_hz with the powertrain plant, runs the
# recording through the fixed-point observer, prints its max and RMS errors against the plant
# for Tas, Fx, Fzf, Fzr, vx, ax, evaluates Figs. 12-16 (sweep), and writes
# build/paper/report.html (Figs. 9-16 as SVG).
#   make paper [CYCLE=FILE] [PARAMS=FILE]
# make run (mk/run.mk) is the same comparison on the built-in drive profile.
# make paper-shot: build/paper/report.png, a headless-Chromium screenshot of the report.
PAPER_DIR    := $(BUILD)/paper
PAPER_FTP75  := $(SHARED)/cycles/ftp75_coldstart_0_505_mps.csv
PAPER_CYCLE   = $(if $(CYCLE),$(CYCLE),$(PAPER_FTP75))
# Without PARAMS, the paper's closed forms alone ([estimator] enable = 0).
PAPER_PARAMS  = --params $(if $(PARAMS),$(PARAMS),host_sim/sim/paper.params)
PAPER_TOOLS  := $(BUILD)/host/plant $(BUILD)/host/report $(BUILD)/host/sweep

.PHONY: paper paper-shot
paper: $(PAPER_TOOLS)
	@mkdir -p $(PAPER_DIR)/sweep
	@echo "  PLANT   $(PAPER_CYCLE) -> $(PAPER_DIR)/cycle.bin"
	$(Q)$(BUILD)/host/plant $(PAPER_PARAMS) --cycle $(PAPER_CYCLE) --out $(PAPER_DIR)/cycle.bin
	@echo "  SWEEP   Figs. 12-16 -> $(PAPER_DIR)/sweep/"
	$(Q)$(BUILD)/host/sweep $(PAPER_PARAMS) --out-dir $(PAPER_DIR)/sweep
	@echo "  REPORT  $(PAPER_DIR)/cycle.bin -> $(PAPER_DIR)/report.html"
	$(Q)$(BUILD)/host/report $(PAPER_PARAMS) --rec $(PAPER_DIR)/cycle.bin \
		--include $(PAPER_DIR)/sweep/sweep.html --out $(PAPER_DIR)/report.html

paper-shot:
	$(Q)command -v chromium >/dev/null || { echo "paper-shot: needs chromium (apt-get install chromium)"; exit 1; }
	$(Q)test -f $(PAPER_DIR)/report.html || { echo "paper-shot: run make paper first"; exit 1; }
	$(Q)chromium --headless --no-sandbox --disable-gpu --hide-scrollbars --window-size=1000,9000 \
		--screenshot=$(PAPER_DIR)/report.png file://$(abspath $(PAPER_DIR)/report.html) 2>/dev/null
	@echo "  SHOT    $(PAPER_DIR)/report.png"
