# host_sim/tools/NAME.c is the main() of build/host/NAME, but for the libraries:
# cli.c is the helpers they share, score.c the target metrics (estscore, report).
TOOL_LIBS    := host_sim/tools/cli.c host_sim/tools/score.c
HOSTLIB_SRCS += $(TOOL_LIBS)
TOOLS        += $(patsubst host_sim/tools/%.c,%,$(filter-out $(TOOL_LIBS),$(wildcard host_sim/tools/*.c)))
