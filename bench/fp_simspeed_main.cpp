// C++ clock loop around a register-wrapped FP unit (rtl/fp_<op>_io.v), for
// bench/fp_simspeed.py. Operands come from a table made before timing starts
// (fp_simspeed.py writes it), so the timed loop is the model plus a few loads;
// results are hashed (FNV-1a over y on out_valid) so two RTL revisions can be
// compared bit for bit.
//
//   simspeed <operands.bin> <cycles>
//
// operands.bin: uint64 count, then count x (a, b, valid) as three uint64 each.
// Prints: "ns_per_cycle <x> hash <h> outputs <n> wall_ns_per_cycle <w>": x is the
// thread's CPU time per cycle (CLOCK_THREAD_CPUTIME_ID: time the loop was not
// running, preempted on a shared host, is not counted), w the wall-clock time.
#include <chrono>
#include <ctime>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "verilated.h"
#include VTOP_H

int main(int argc, char** argv) {
    if (argc < 3) {
        std::fprintf(stderr, "usage: %s operands.bin cycles\n", argv[0]);
        return 2;
    }
    FILE* fh = std::fopen(argv[1], "rb");
    if (!fh) { std::perror(argv[1]); return 2; }
    uint64_t n = 0;
    if (std::fread(&n, 8, 1, fh) != 1 || n == 0) { std::fprintf(stderr, "bad table\n"); return 2; }
    std::vector<uint64_t> tab(3 * n);
    if (std::fread(tab.data(), 8, 3 * n, fh) != 3 * n) { std::fprintf(stderr, "short table\n"); return 2; }
    std::fclose(fh);
    const uint64_t cycles = std::strtoull(argv[2], nullptr, 10);

    VerilatedContext ctx;
    VTOP top(&ctx);
    top.clk = 0; top.rst = 1; top.in_valid = 0; top.a = 0; top.b = 0;
    top.eval();
    for (int i = 0; i < 4; ++i) { top.clk = 1; top.eval(); top.clk = 0; top.eval(); }
    top.rst = 0;

    uint64_t h = 1469598103934665603ULL, outs = 0, k = 0;
    timespec c0, c1;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &c0);
    auto t0 = std::chrono::steady_clock::now();
    for (uint64_t c = 0; c < cycles; ++c) {
        const uint64_t* e = &tab[3 * k];
        top.a = e[0];
        top.b = e[1];
        top.in_valid = (uint8_t)e[2];
        top.clk = 1; top.eval();
        if (top.out_valid) { h = (h ^ (uint64_t)top.y) * 1099511628211ULL; ++outs; }
        top.clk = 0; top.eval();
        if (++k == n) k = 0;
    }
    auto t1 = std::chrono::steady_clock::now();
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &c1);
    // Drain (untimed) so both revisions hash every operation, whatever their latency.
    top.in_valid = 0;
    for (int c = 0; c < 64; ++c) {
        top.clk = 1; top.eval();
        if (top.out_valid) { h = (h ^ (uint64_t)top.y) * 1099511628211ULL; ++outs; }
        top.clk = 0; top.eval();
    }
    double wall = std::chrono::duration<double, std::nano>(t1 - t0).count() / (double)cycles;
    double cpu = ((double)(c1.tv_sec - c0.tv_sec) * 1e9 + (double)(c1.tv_nsec - c0.tv_nsec)) /
                 (double)cycles;
    std::printf("ns_per_cycle %.3f hash %016llx outputs %llu wall_ns_per_cycle %.3f\n", cpu,
                (unsigned long long)h, (unsigned long long)outs, wall);
    top.final();
    return 0;
}
