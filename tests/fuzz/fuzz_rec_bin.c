/* libFuzzer target: the binary recording reader (host_sim/io/rec_bin.c); see fuzz_recording.h. */
#include "fuzz_recording.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_recording(data, size, ".bin");
    return 0;
}
