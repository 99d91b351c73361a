/* The recording format's constants that are data (rec_format.h), defined once for the readers
 * and the writer. */
#include "rec_format.h"

const unsigned char BIN_MAGIC[8] = { 'E', 'V', 'R', 'E', 'C', '\r', '\n', 0x1a };
const char *const RAW_NAME[IN_N] = { "ia_cnt", "ib_cnt", "ic_cnt", "theta_cnt" };
const char *const PHYS_NAME[IN_N] = { "ia_A", "ib_A", "ic_A", "theta_m_rad" };
const char *const RAW_V_NAME[VIN_N] = { "va_cnt", "vb_cnt", "vc_cnt", "vdc_cnt" };
const char *const PHYS_V_NAME[VIN_N] = { "va_V", "vb_V", "vc_V", "vdc_V" };

int rec_ends_with(const char *s, const char *suffix)
{
    size_t n = strlen(s), m = strlen(suffix);
    return n >= m && strcmp(s + n - m, suffix) == 0;
}
