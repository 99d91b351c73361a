# host_sim/tool_NAME.c is the main() of build/host/NAME; every other .c here is library code.
HOSTLIB_SRCS += $(filter-out host_sim/tool_%.c,$(wildcard host_sim/*.c))
TOOLS        += $(patsubst host_sim/tool_%.c,%,$(wildcard host_sim/tool_*.c))
