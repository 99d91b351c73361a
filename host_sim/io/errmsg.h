/* The host library's one way to fill a caller's error buffer ("FILE:LINE: field: why"). */
#ifndef ERRMSG_H
#define ERRMSG_H

#include <stddef.h>

/* vsnprintf into err (nothing when err is NULL or errlen 0). Returns -1, so that a parser can
 * `return err_say(...)` on failure. */
#if defined(__GNUC__)
__attribute__((format(printf, 3, 4)))
#endif
int err_say(char *err, size_t errlen, const char *fmt, ...);

#endif
