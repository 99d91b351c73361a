# host_sim/report/: what the report tools draw and score with (SVG plots, the estimators' target
# metrics that estscore and report share).
HOSTLIB_SRCS += $(wildcard host_sim/report/*.c)
