# host_sim/sim/: the powertrain plant, scenario synthesis, the built-in profile, fault injection.
HOSTLIB_SRCS += $(wildcard host_sim/sim/*.c)
