# host_sim/tools/NAME.c is the main() of build/host/NAME; cli.c is the helpers they share.
HOSTLIB_SRCS += host_sim/tools/cli.c
TOOLS        += $(patsubst host_sim/tools/%.c,%,$(filter-out host_sim/tools/cli.c,$(wildcard host_sim/tools/*.c)))
