# make lint: static analysis of the target code, every .c an image of board/*/board.mk builds
# (the firmware/ core, its tasks and packing, the boards' code) and the headers they include,
# with cppcheck's MISRA C:2012 addon and clang-tidy. Zero findings outside
# docs/misra-deviations.md, whose rules map to lint/cppcheck-suppressions.txt; clang-tidy's
# checks are in lint/clang-tidy.yaml. The same script is a part of make test (tests/sh/lint.sh);
# here it also prints every finding.
.PHONY: lint lint-images
lint:
	$(Q)BUILD=$(BUILD) LINT_VERBOSE=1 sh tests/sh/lint.sh
# The lint's view of the targets (from FW_IMAGE): one line per image, "board image source...".
lint-images:
	@$(foreach i,$(FW_IMAGES),echo '$(subst /, ,$(i)) $($(subst /,_,$(i))_SRCS)';)
