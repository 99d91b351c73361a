/* The C library routines gcc may call on its own even in a freestanding build (struct copies,
 * zeroing loops; GCC manual, "C Dialect Options", -ffreestanding): memcpy, memmove, memset,
 * memcmp. Byte loops: they run at start-up and on struct copies of a few dozen bytes, never
 * on a hot path worth tuning. This file is compiled with -fno-tree-loop-distribute-patterns
 * so that gcc does not turn the loops back into calls to themselves. */
#include <stddef.h>
#include <stdint.h>

void *memcpy(void *restrict dst, const void *restrict src, size_t n);
void *memmove(void *dst, const void *src, size_t n);
void *memset(void *dst, int c, size_t n);
int memcmp(const void *a, const void *b, size_t n);

void *memcpy(void *restrict dst, const void *restrict src, size_t n)
{
    uint8_t *d = dst;
    const uint8_t *s = src;
    size_t i;
    for (i = 0; i < n; i++) {
        d[i] = s[i];
    }
    return dst;
}

void *memmove(void *dst, const void *src, size_t n)
{
    uint8_t *d = dst;
    const uint8_t *s = src;
    size_t i;
    if (d < s) {
        for (i = 0; i < n; i++) {
            d[i] = s[i];
        }
    } else {
        for (i = n; i > 0u; i--) {
            d[i - 1u] = s[i - 1u];
        }
    }
    return dst;
}

void *memset(void *dst, int c, size_t n)
{
    uint8_t *d = dst;
    size_t i;
    for (i = 0; i < n; i++) {
        d[i] = (uint8_t)c;
    }
    return dst;
}

int memcmp(const void *a, const void *b, size_t n)
{
    const uint8_t *x = a;
    const uint8_t *y = b;
    size_t i;
    int r = 0;
    /* the first difference decides; equal bytes give 0 and the loop goes on */
    for (i = 0; (i < n) && (r == 0); i++) {
        r = (int)x[i] - (int)y[i];
    }
    return r;
}
