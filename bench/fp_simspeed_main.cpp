// C++ clock loop around a register-wrapped FP unit (rtl/fp_<op>_io.v), for
// bench/fp_simspeed.py. Operands come from a table made before timing starts
// (fp_simspeed.py writes it), so the timed loop is the model plus a few loads;
// results are hashed (FNV-1a over y in every cycle with out_valid high) so two RTL
// revisions can be compared bit for bit.
//
//   simspeed <operands.bin> <cycles> [api|root]
//
// operands.bin: uint64 count, then count x (a, b, valid) as three uint64 each.
// Prints: "ns_per_cycle <x> hash <h> outputs <n> wall_ns_per_cycle <w>": x is the
// thread's CPU time per cycle (CLOCK_THREAD_CPUTIME_ID: time the loop was not
// running, preempted on a shared host, is not counted), w the wall-clock time.
//
// Two evaluations per cycle (clk = 1, clk = 0): Verilator detects the rising edge
// by comparing clk with its value at the previous evaluation, so the falling edge
// has to be evaluated too; one eval() per cycle is not possible with a clock input.
//
// Modes (the same model and the same loop, only the entry point differs):
//   api   Vtop::eval() (Verilator's public API). Each call also runs Verilator's
//         per-evaluation housekeeping: VlDeleter::deleteAll (a mutex lock/unlock)
//         and Verilated::endOfEval (thread message queues). For these designs
//         (no classes, no DPI, one thread) it does nothing, but it costs about
//         200 host instructions and two atomic operations per call: ~30 ns per
//         cycle on the development host, the same for every RTL revision.
//   root  the model's own evaluation function (Vtop___024root___eval, what
//         eval() calls between the housekeeping), after the first eval() has done
//         the initialisation. It computes exactly what eval() computes for this
//         design (the hash is the same), without the fixed cost, so the figure is
//         the cost of the RTL. The function is internal to the Verilated model
//         (declared here, not in the public header).
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <vector>

#include "verilated.h"
#include VTOP_H
#include VROOT_H

void VROOT_EVAL(VROOT*);

namespace {

// One clock cycle: inputs are set by the caller; rising edge, sample the outputs
// into the hash, falling edge. The hash update is branch-free (out_valid selects
// by mask), so the loop itself adds no data-dependent branch at low input duty.
template <bool kRoot>
inline void cycle(VTOP& top, uint64_t& h, uint64_t& outs) {
    top.clk = 1;
    if (kRoot) VROOT_EVAL(top.rootp); else top.eval();
    const uint64_t ov = top.out_valid & 1u, m = 0 - ov;
    h = (((h ^ (uint64_t)top.y) * 1099511628211ULL) & m) | (h & ~m);
    outs += ov;
    top.clk = 0;
    if (kRoot) VROOT_EVAL(top.rootp); else top.eval();
}

template <bool kRoot>
void run(VTOP& top, const std::vector<uint64_t>& tab, uint64_t n, uint64_t cycles,
         uint64_t& h, uint64_t& outs) {
    const uint64_t* e = tab.data();
    const uint64_t* const end = e + 3 * n;
    for (uint64_t c = 0; c < cycles; ++c) {
        top.a = e[0];
        top.b = e[1];
        top.in_valid = (uint8_t)e[2];
        cycle<kRoot>(top, h, outs);
        e += 3;
        if (e == end) e = tab.data();
    }
}

}  // namespace

int main(int argc, char** argv) {
    if (argc < 3) {
        std::fprintf(stderr, "usage: %s operands.bin cycles [api|root]\n", argv[0]);
        return 2;
    }
    const bool root = argc > 3 && std::strcmp(argv[3], "root") == 0;
    if (argc > 3 && !root && std::strcmp(argv[3], "api") != 0) {
        std::fprintf(stderr, "mode must be api or root, not %s\n", argv[3]);
        return 2;
    }
    FILE* fh = std::fopen(argv[1], "rb");
    if (!fh) { std::perror(argv[1]); return 2; }
    uint64_t n = 0;
    if (std::fread(&n, 8, 1, fh) != 1 || n == 0 || n > (1u << 26)) {
        std::fprintf(stderr, "bad table\n");
        return 2;
    }
    std::vector<uint64_t> tab(3 * n);
    if (std::fread(tab.data(), 8, 3 * n, fh) != 3 * n) { std::fprintf(stderr, "short table\n"); return 2; }
    std::fclose(fh);
    const uint64_t cycles = std::strtoull(argv[2], nullptr, 10);

    VerilatedContext ctx;
    VTOP top(&ctx);
    // Initialisation (static/initial blocks, settle) always through eval().
    top.clk = 0; top.rst = 1; top.in_valid = 0; top.a = 0; top.b = 0;
    top.eval();
    for (int i = 0; i < 4; ++i) { top.clk = 1; top.eval(); top.clk = 0; top.eval(); }
    top.rst = 0;

    uint64_t h = 1469598103934665603ULL, outs = 0;
    timespec c0, c1;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &c0);
    auto t0 = std::chrono::steady_clock::now();
    if (root) run<true>(top, tab, n, cycles, h, outs);
    else      run<false>(top, tab, n, cycles, h, outs);
    auto t1 = std::chrono::steady_clock::now();
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &c1);
    // Drain (untimed) so both revisions hash every operation, whatever their latency.
    top.in_valid = 0;
    for (int c = 0; c < 64; ++c) cycle<false>(top, h, outs);
    double wall = std::chrono::duration<double, std::nano>(t1 - t0).count() / (double)cycles;
    double cpu = ((double)(c1.tv_sec - c0.tv_sec) * 1e9 + (double)(c1.tv_nsec - c0.tv_nsec)) /
                 (double)cycles;
    std::printf("ns_per_cycle %.3f hash %016llx outputs %llu wall_ns_per_cycle %.3f\n", cpu,
                (unsigned long long)h, (unsigned long long)outs, wall);
    top.final();
    return 0;
}
