# host_sim/report/: what the report and sweep tools draw with (SVG).
HOSTLIB_SRCS += $(wildcard host_sim/report/*.c)
