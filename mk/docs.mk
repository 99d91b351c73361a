# make docs: refresh the generated tables of README.md (signals, params keys) from the tools
# that own them; tests/sh/docs.sh fails when README.md and the tools disagree.
.PHONY: docs
docs: $(BUILD)/host/calib
	$(Q)sh tests/sh/docs.sh --update
