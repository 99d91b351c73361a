TEST_SRCS += $(wildcard tests/*.c)
