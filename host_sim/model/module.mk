# host_sim/model/: the params file, the calibration compiler and the double reference observer.
HOSTLIB_SRCS += $(wildcard host_sim/model/*.c)
