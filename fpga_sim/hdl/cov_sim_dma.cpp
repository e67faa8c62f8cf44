// The DMA buffers of cov_sim_harness.v (simulation only).
//
// The harness reads the job's input words and writes the output words here through
// DPI-C, one C call per word, inside the model's clock edge. The cocotb driver runs in
// the same process (cocotb's embedded Python) and reaches the cov_dma_* functions
// through ctypes (the executable exports them: -Wl,--export-dynamic-symbol), so a whole
// job moves in with one memcpy and out with another: no VPI access per word and no
// Python per cycle.
#include <cstdint>
#include <cstring>
#include <vector>

#include "Vtop__Dpi.h"  // the prototypes Verilator derives from the harness imports

namespace {
std::vector<uint64_t> in_buffer;
std::vector<uint64_t> out_buffer;
uint64_t out_dropped = 0;  // words the harness wrote past the announced capacity
}  // namespace

extern "C" {

// ---- called by the driver (ctypes)

// Copies the job's input stream (count words) into the input buffer.
void cov_dma_load(const uint64_t *words, uint64_t count) {
    in_buffer.assign(words, words + count);
}

// Clears the output buffer and sizes it for capacity words.
void cov_dma_expect(uint64_t capacity) {
    out_buffer.assign(capacity, 0);
    out_dropped = 0;
}

// Copies the first count output words to dst (count <= capacity); returns the number
// of words the harness wrote beyond the capacity (0 for a well-formed job).
uint64_t cov_dma_fetch(uint64_t *dst, uint64_t count) {
    if (count > out_buffer.size()) count = out_buffer.size();
    std::memcpy(dst, out_buffer.data(), count * sizeof(uint64_t));
    return out_dropped;
}

// ---- called by the harness (DPI-C)

unsigned long long cov_dma_in_word(unsigned int index) {
    return index < in_buffer.size() ? in_buffer[index] : 0;
}

void cov_dma_out_word(unsigned int index, unsigned long long value) {
    if (index < out_buffer.size()) {
        out_buffer[index] = value;
    } else {
        ++out_dropped;
    }
}

}  // extern "C"
