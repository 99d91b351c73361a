# hal/ code built for the host: the host stub and the board-independent PWM task.
HOSTLIB_SRCS += $(wildcard hal/*.c)
