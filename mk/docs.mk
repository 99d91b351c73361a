# make docs: refresh the generated tables of docs/signals.md (calib --signals) and
# docs/params.md (calib --keys) from the tool that owns them; tests/sh/docs.sh fails when the
# docs and the tool disagree, or when a link between the docs names no file.
.PHONY: docs
docs: $(BUILD)/host/calib
	$(Q)sh tests/sh/docs.sh --update
