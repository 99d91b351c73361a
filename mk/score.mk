# make score: issue 9's target metrics (build/host/estscore) on make score's drives, each
# recorded once by the plant and replayed with the blending known and unknown (mk/score.sh):
#   - the standard drives: the built-in profile and every cycle of $(SHARED)/cycles (*_mps.csv)
#     under DRIVE's conditions (mk/run.mk: the real drive by default), and the slip event of
#     make run-slip (SLIP, SLIP_CYCLE);
#   - the cars the params describe imperfectly (issue 19), host_sim/sim/*.params on the
#     stop-and-go cycles stop_go_heavy.csv and stop_go_city.csv (written by `drivegen --seed 19
#     --class suv` and `--class city`): heavy_suv, van, city_car, paper_light;
#   - issue 22's motors on the built-in profile under the real drive's conditions: warm_drive
#     (the magnet 25 -> 140 degC), magnet_plus4 and magnet_minus4 (+-4 % at delivery),
#     saturating (the q axis; its map host_sim/sim/saturating_map.csv);
#   - SEED=n: the random drive drivegen makes of seed n (its class drawn, or CLASS=); SEEDS=k:
#     k of them, seeds n .. n + k - 1 (SEED 1 by default). STANDARD=0 leaves the standard drives out.
# Replay's estimates go every SCORE_EVERY samples (20: one row per background block) into
# build/score/NAME/{known,unknown}.csv, estscore's lines into {known,unknown}.txt, shown
# prefixed with the drive's name; build/score/table.txt has the verdicts. The recording (about
# 1 MB per second driven) is removed after scoring unless KEEP=1. Run time on 2 cores: see
# docs/measured.md.
SCORE_DIR   := $(BUILD)/score
SCORE_EVERY ?= 20
SCORE_TOOLS  = $(BUILD)/host/plant $(BUILD)/host/replay $(BUILD)/host/estscore $(BUILD)/host/drivegen
STANDARD    ?= 1
SIM         := host_sim/sim
DRIVE_FILE   = $(or $(PARAMS),$(DRIVE))
SCORE_STD    = builtin $(DRIVE_FILE) --builtin \
               $(foreach c,$(sort $(wildcard $(SHARED)/cycles/*_mps.csv)),$(basename $(notdir $(c))) $(DRIVE_FILE) --cycle=$(c)) \
               slip_launch $(SLIP) --cycle=$(SLIP_CYCLE)
SCORE_NEW    = heavy_suv $(SIM)/heavy_suv.params --cycle=$(SIM)/stop_go_heavy.csv \
               van $(SIM)/van.params --cycle=$(SIM)/stop_go_heavy.csv \
               city_car $(SIM)/city_car.params --cycle=$(SIM)/stop_go_city.csv \
               paper_light $(SIM)/paper_light.params --cycle=$(SIM)/stop_go_city.csv \
               warm_drive $(SIM)/warm_drive.params --builtin \
               magnet_plus4 $(SIM)/magnet_plus4.params --builtin \
               magnet_minus4 $(SIM)/magnet_minus4.params --builtin \
               saturating $(SIM)/saturating.params --builtin
SEED_LIST    = $(if $(or $(SEED),$(SEEDS)),$(shell seq $(or $(SEED),1) $$(( $(or $(SEED),1) + $(or $(SEEDS),1) - 1 ))))
SCORE_SEEDS  = $(foreach s,$(SEED_LIST),seed$(s) $(SCORE_DIR)/seed$(s).params --cycle=$(SCORE_DIR)/seed$(s).csv)

.PHONY: score
score: $(SCORE_TOOLS)
	$(Q)mkdir -p $(SCORE_DIR) && for s in $(SEED_LIST); do \
		$(BUILD)/host/drivegen --seed $$s $(if $(CLASS),--class $(CLASS)) \
			--params $(SCORE_DIR)/seed$$s.params --cycle $(SCORE_DIR)/seed$$s.csv || exit 1; \
	done
	$(Q)BUILD=$(BUILD) EVERY=$(SCORE_EVERY) KEEP=$(KEEP) sh mk/score.sh $(SCORE_DIR) \
		$(if $(filter 1,$(STANDARD)),$(SCORE_STD)) $(SCORE_NEW) $(SCORE_SEEDS)
