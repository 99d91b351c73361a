/* The XCP slave's regions on a board (firmware/comm/xcp_port.h's xcp_port_locate_fn): each at
 * its object's own address, the linked image's symbol the A2L names. */
#ifndef XCP_BOARD_H
#define XCP_BOARD_H

#include <stdint.h>

uint8_t *xcp_board_locate(uint32_t region, const void *obj, uint32_t *addr);

#endif
