/* See errmsg.h. */
#include "errmsg.h"

#include <stdarg.h>
#include <stdio.h>

int err_say(char *err, size_t errlen, const char *fmt, ...)
{
    va_list ap;
    if (err != NULL && errlen > 0u) {
        va_start(ap, fmt);
        (void)vsnprintf(err, errlen, fmt, ap);
        va_end(ap);
    }
    return -1;
}
