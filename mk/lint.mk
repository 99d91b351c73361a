# make lint: static analysis of the target code (firmware/, hal/) with cppcheck's MISRA C:2012
# addon and clang-tidy. Zero findings outside docs/misra-deviations.md, whose rules map to
# lint/cppcheck-suppressions.txt; clang-tidy's checks are in lint/clang-tidy.yaml. The same
# script is a part of make test (tests/sh/lint.sh); here it also prints every finding.
.PHONY: lint
lint:
	$(Q)BUILD=$(BUILD) LINT_VERBOSE=1 sh tests/sh/lint.sh
