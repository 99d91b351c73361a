FW_SRCS += $(wildcard firmware/*.c)
