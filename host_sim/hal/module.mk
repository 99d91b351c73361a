# host_sim/hal/: the host's board, the HAL contract (hal/hal.h) played from a recording.
HOSTLIB_SRCS += $(wildcard host_sim/hal/*.c)
