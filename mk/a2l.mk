# make a2l: the A2L of every board's image beside it (build/<board>/ev_observer.a2l), written by
# the calibration compiler (calib --a2l) from the image's symbols (arm-none-eabi-nm -S) and the
# EPK in it. Before it, the target compiler compiles calib --a2l-check's file, which fails on
# any field whose offset in the A2L (the host's) is not the target's. An image without the XCP
# slave (no xcp_view) gets no A2L, and make a2l says so. docs/formats.md, "A2L".
.PHONY: a2l
A2L_TGT_CFLAGS = $(filter-out -MMD -MP -fstack-usage,$(TGT_CFLAGS))

define A2L_BOARD
$(BUILD)/$(1)/gen/a2l_check.c: $(CALIB_TOOL)
	@mkdir -p $$(@D)
	$$(Q)$(CALIB_TOOL) --a2l-check $$@ >/dev/null
$(BUILD)/$(1)/gen/a2l_check.o: $(BUILD)/$(1)/gen/a2l_check.c
	@$$(if $$(Q),echo "  CC $(1)  $$<")
	$$(Q)$$(TGT_CC) $$(A2L_TGT_CFLAGS) $$($(1)_CFLAGS) -c $$< -o $$@
.PHONY: a2l-$(1)
a2l-$(1): $(BUILD)/$(1)/$(1).elf $(BUILD)/$(1)/gen/a2l_check.o $(CALIB_TOOL)
	$$(Q)$$(TGT_NM) -S $(BUILD)/$(1)/$(1).elf >$(BUILD)/$(1)/$(1).nm
	$$(Q)if grep -q ' xcp_view$$$$' $(BUILD)/$(1)/$(1).nm; then \
	    $(CALIB_TOOL) $$(if $$(PARAMS),--params $$(PARAMS)) --a2l $(BUILD)/$(1)/ev_observer.a2l \
	        --symbols $(BUILD)/$(1)/$(1).nm --elf $(BUILD)/$(1)/$(1).elf >/dev/null && \
	    echo "  A2L     $(BUILD)/$(1)/ev_observer.a2l"; \
	else \
	    rm -f $(BUILD)/$(1)/ev_observer.a2l; \
	    echo "a2l: $(1): the image has no XCP slave (no symbol xcp_view): no A2L written"; \
	fi
a2l: a2l-$(1)
endef
$(foreach b,$(BOARDS),$(eval $(call A2L_BOARD,$(b))))
