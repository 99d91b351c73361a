/* libFuzzer target: the telemetry frame decoder (firmware/comm/frame.c), the way the host
 * decoder (host_sim/tools/decode.c) meets a byte stream: at every offset. Properties: no crash
 * or sanitizer report; a frame that decodes re-encodes to exactly its bytes (the decoder
 * accepts nothing the encoder would not write). */
#include <string.h>
#include "frame.h"
#include "fuzz_file.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    size_t k;
    for (k = 0; k + FRAME_BYTES <= size; k++) {
        uint16_t seq;
        uint32_t sample;
        obs_output_t o;
        if (frame_decode(data + k, &seq, &sample, &o) == FRAME_OK) {
            uint8_t again[FRAME_BYTES];
            FUZZ_ASSERT(frame_encode(again, seq, sample, &o) == FRAME_BYTES, "length");
            FUZZ_ASSERT(memcmp(again, data + k, FRAME_BYTES) == 0, "round trip at offset %zu", k);
        }
    }
    return 0;
}
