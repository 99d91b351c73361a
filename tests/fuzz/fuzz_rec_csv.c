/* libFuzzer target: the CSV recording reader (host_sim/io/rec_csv.c); see fuzz_recording.h. */
#include "fuzz_recording.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_recording(data, size, ".csv");
    return 0;
}
