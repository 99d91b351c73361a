/* PLACEHOLDER (core owner replaces): fixed-point types and primitives. */
#ifndef FIXED_H
#define FIXED_H
#include <stdint.h>
typedef int16_t q15_t;
typedef int32_t q31_t;
#endif
