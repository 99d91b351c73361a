# firmware/: all that runs on every board. The core (observer, diagnosis, estimators) at the
# top; the tasks that run it and the packing of what it sends in their own folders.
FW_SRCS      += $(wildcard firmware/*.c)
FW_TASK_SRCS += $(wildcard firmware/task/*.c)
FW_COMM_SRCS += $(wildcard firmware/comm/*.c)
