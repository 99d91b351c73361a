# host_sim/io/: the file formats: recordings, the estimates CSV, drive cycles, target files.
HOSTLIB_SRCS += $(wildcard host_sim/io/*.c)
