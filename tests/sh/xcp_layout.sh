#!/bin/sh
# The XCP slave's packets as an independent master reads them: firmware/comm/xcp.c, built into
# a shared object with a small memory map, driven from Debian's scapy
# (scapy.contrib.automotive.xcp), which builds every request and dissects every response by its
# own field layouts. Each positive response must be recognised as the answer to its request
# and carry the values the map and the configuration give. No QEMU: the layouts only.
. tests/sh/lib.sh

build_glue() {
    cat >"$T/glue.c" <<'EOF'
#include <string.h>
#include "xcp.h"
static uint8_t view[16], work[16], ram[8], rom[16], ref[16], stage[16];
static xcp_region_t regions[4];
static xcp_config_t cfg;
static xcp_t x;
static int commit(void *c, const uint8_t *im, uint32_t n) { (void)c; memcpy(work, im, n); return 0; }
static uint32_t clk(void *c) { (void)c; return 123456u; }
void glue_init(void);
uint32_t glue_cmd(const uint8_t *c, uint32_t n, uint8_t *res);
void glue_sample(uint32_t ev, uint32_t s);
uint32_t glue_dto(uint8_t *d);
void glue_init(void)
{
    int i;
    for (i = 0; i < 16; i++) {
        view[i] = (uint8_t)(0xA0 + i);
        work[i] = (uint8_t)(0x40 + i);
        ref[i] = (uint8_t)(0x80 + i);
    }
    memcpy(rom, "EPK_1", 5);
    regions[0] = (xcp_region_t){ 0x20000000u, 16, view, 0, 1 };
    regions[1] = (xcp_region_t){ 0x20001000u, 16, work, 0, 0 };
    regions[2] = (xcp_region_t){ 0x20002000u, 8, ram, 1, 0 };
    regions[3] = (xcp_region_t){ 0x08000100u, 16, rom, 0, 0 };
    cfg.id = "ev_observer";
    cfg.epk = "EPK_1";
    cfg.epk_addr = 0x08000100u;
    cfg.regions = regions;
    cfg.n_regions = 4;
    cfg.cal_addr = 0x20001000u;
    cfg.cal_size = 16;
    cfg.cal_stage = stage;
    cfg.cal_reference = ref;
    cfg.cal_commit = commit;
    cfg.clock = clk;
    cfg.ts_unit_ns = 50000;
    cfg.event_period[0] = 20;
    cfg.event_period[1] = 200;
    xcp_init(&x, &cfg);
}
uint32_t glue_cmd(const uint8_t *c, uint32_t n, uint8_t *res) { return xcp_command(&x, c, n, res); }
void glue_sample(uint32_t ev, uint32_t s) { xcp_daq_sample(&x, ev, s, NULL); }
uint32_t glue_dto(uint8_t *d) { return xcp_dto_next(&x, d); }
EOF
    ${HOST_CC:-gcc} -std=c99 -O1 -shared -fPIC -Wall -Werror -Ifirmware/comm "$T/glue.c" \
        firmware/comm/xcp.c -o "$T/libxcp.so"
}

check_layouts() {
    "$PY" - "$T/libxcp.so" <<'EOF'
import binascii, ctypes, sys, logging
logging.getLogger('scapy').setLevel(logging.ERROR)
from scapy.config import conf
from scapy.contrib.automotive.xcp.xcp import CTORequest, CTOResponse, DTO
from scapy.contrib.automotive.xcp import cto_commands_master as m
lib = ctypes.CDLL(sys.argv[1])
lib.glue_init()
bad = []

def send(req):
    b = bytes(CTORequest() / req)
    out = (ctypes.c_uint8 * 8)()
    n = lib.glue_cmd(b, len(b), out)
    res = CTOResponse(bytes(out[:n]))
    if not res.answers(CTORequest(b)) or res.packet_code != 0xFF:
        bad.append('%s: %s is not its positive response' % (req.name, bytes(out[:n]).hex()))
    return res.payload

def want(what, got, value):
    if got != value:
        bad.append('%s = %r, want %r' % (what, got, value))

r = send(m.Connect(connection_mode=0))   # scapy takes byte order, MAX_CTO/DTO, AG from it
want('CONNECT resource', (r.resource.cal_pag, r.resource.daq, r.resource.pgm), (1, 1, 0))
want('CONNECT Intel byte order', conf.contribs['XCP']['byte_order'], 0)
want('CONNECT MAX_CTO, MAX_DTO, AG', (conf.contribs['XCP']['MAX_CTO'], conf.contribs['XCP']['MAX_DTO'],
     conf.contribs['XCP']['Address_Granularity_Byte']), (8, 8, 1))
r = send(m.GetStatus())
want('GET_STATUS protection', int(r.current_resource_protection_status), 0)
r = send(m.GetCommModeInfo())
want('GET_COMM_MODE_INFO driver', r.xcp_driver_version_number, 0x10)
r = send(m.GetId(identification_type=1))
want('GET_ID mode, length', (r.mode, r.length), (0, 11))
want('UPLOAD of the name', send(m.Upload(nr_of_data_elements=7)).element + send(m.Upload(nr_of_data_elements=4)).element, b'ev_observer')
want('GET_ID EPK length', send(m.GetId(identification_type=5)).length, 5)
want('UPLOAD of the EPK', send(m.Upload(nr_of_data_elements=5)).element, b'EPK_1')
want('SHORT_UPLOAD', send(m.ShortUpload(nr_of_data_elements=4, address=0x20000004)).element, bytes([0xA4, 0xA5, 0xA6, 0xA7]))
send(m.SetMta(address=0x08000100))
r = send(m.BuildChecksum(block_size=5))
want('BUILD_CHECKSUM', (r.checksum_type, r.checksum), (8, binascii.crc_hqx(b'EPK_1', 0xFFFF)))
want('GET_CAL_PAGE XCP', send(m.GetCalPage(access_mode=2, data_segment_num=0)).logical_data_page_number, 1)
send(m.SetCalPage(mode=0x83, data_segment_num=0, data_page_num=1))
want('GET_CAL_PAGE ECU', send(m.GetCalPage(access_mode=1, data_segment_num=0)).logical_data_page_number, 1)
r = send(m.GetDaqProcessorInfo())
want('DAQ processor', (r.daq_properties.daq_config_type, r.daq_properties.timestamp_supported,
     r.daq_properties.overload_event, r.max_daq, r.max_event_channel, r.min_daq), (1, 1, 1, 4, 2, 0))
want('identification field: absolute', (conf.contribs['XCP']['identification_field_type_0'],
     conf.contribs['XCP']['identification_field_type_1']), (False, False))
r = send(m.GetDaqResolutionInfo())
want('timestamp size, ticks, fixed', (conf.contribs['XCP']['timestamp_size'], r.timestamp_ticks,
     r.timestamp_mode.timestamp_fixed), (4, 50, 1))
want('timestamp unit 1 us', int(r.timestamp_mode) >> 4, 3)
r = send(m.GetDaqEventInfo(event_channel_num=0))
want('event 0', (r.event_channel_name_length, r.event_channel_time_cycle, r.event_channel_time_unit), (5, 1, 6))
want('event 0 name', send(m.Upload(nr_of_data_elements=5)).element, b'block')
for req in (m.FreeDaq(), m.AllocDaq(daq_count=1), m.AllocOdt(daq_list_num=0, odt_count=2),
            m.AllocOdtEntry(daq_list_num=0, odt_num=0, odt_entries_count=1),
            m.AllocOdtEntry(daq_list_num=0, odt_num=1, odt_entries_count=2),
            m.SetDaqPtr(daq_list_num=0, odt_num=0, odt_entry_num=0),
            m.WriteDaq(bit_offset=0xFF, size_of_daq_element=2, address=0x20000000),
            m.SetDaqPtr(daq_list_num=0, odt_num=1, odt_entry_num=0),
            m.WriteDaq(bit_offset=0xFF, size_of_daq_element=4, address=0x20000004),
            m.WriteDaq(bit_offset=0xFF, size_of_daq_element=2, address=0x20000008),
            m.SetDaqListMode(mode=0x10, daq_list_num=0, event_channel_num=0,
                             transmission_rate_prescaler=1, daq_list_prio=0)):
    send(req)
want('START_STOP_DAQ_LIST first PID', send(m.StartStopDaqList(mode=2, daq_list_number=0)).first_pid, 0)
send(m.StartStopSynch(mode=1))
want('GET_DAQ_CLOCK', send(m.GetDaqClock()).receive_timestamp, 123456)
lib.glue_sample(0, 0x01020304)
d = (ctypes.c_uint8 * 8)()
n = lib.glue_dto(d)
# scapy's DTO is what follows the PID, and it reads a timestamp in every DTO (only a list
# sample's first has one)
dto = DTO(bytes(d[1:n]))
want('first DTO', (d[0], dto.timestamp, dto.data), (0, bytes([4, 3, 2, 1]), bytes([0xA0, 0xA1])))
n = lib.glue_dto(d)
want('second DTO', bytes(d[:n]), bytes([1, 0xA4, 0xA5, 0xA6, 0xA7, 0xA8, 0xA9]))
for b in bad:
    print(b)
sys.exit(1 if bad else 0)
EOF
}

if have_py "the XCP slave's packets through scapy" "scapy" "python3-scapy"; then
    ok "xcp.c builds into a shared object for the check" build_glue
    ok "scapy builds the requests and dissects each answer as the values the map gives" check_layouts
fi
finish
