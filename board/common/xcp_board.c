/* The XCP slave's regions on a board (see xcp_board.h). */
#include "xcp_board.h"

/* A 32-bit target: an object's address is its XCP address. The read-only regions (the
 * reference page, the EPK) lose their const here; the slave writes only a writable region. */
uint8_t *xcp_board_locate(uint32_t region, const void *obj, uint32_t *addr)
{
    (void)region;
    *addr = (uint32_t)(uintptr_t)obj;
    return (uint8_t *)(uintptr_t)obj;
}
