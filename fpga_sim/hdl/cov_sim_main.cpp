// The simulator's main loop for cov_sim_harness.v (simulation only): cocotb's Verilator
// main loop (cocotb/share/lib/verilator/verilator.cpp, which fpga_sim.build replaces with
// this file for the harness), with the clock generated here instead of by a Verilog delay
// loop, and the per-time-slot VPI work skipped while nothing on the cocotb side can be due.
//
// The clock: the top has a public register `clk` (reset to 0) and a constant output
// `clk_period_ps`. At every multiple k * clk_period_ps (k >= 1) this loop sets clk to 1 and
// evaluates the model; the harness drops clk again by a non-blocking assignment of the same
// rising edge, so one evaluation is one cycle and no --timing scheduler (coroutine resume,
// delay queue, their allocations) runs at all.
//
// Time slots: a slot runs exactly cocotb's sequence (evaluate; inertial writes; value-change
// callbacks, repeated while they write; ReadWrite; ReadOnly; advance time; NextSimTime;
// timed callbacks) unless it is *quiet*: no callback of any kind has run since the previous
// full slot and no timed callback is due in it. Python can register a callback only from
// inside one, so a quiet slot has no ReadWrite / ReadOnly / NextSimTime callbacks to call,
// and its only possible event is a watched signal changing: it evaluates the clock edge and
// calls the value-change callbacks, and if one of them runs, finishes the slot the full way.
// While a job runs (the driver asleep until irq or its budget Timer) every cycle is quiet.
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>  // std::exit
#include <memory>
#include <string>

#include "Vtop.h"
#include "verilated.h"
#include "verilated_syms.h"  // VerilatedScopeNameMap (the error message)
#include "verilated_vpi.h"

#ifndef COV_SIM_TOP
#error "COV_SIM_TOP (the top module's name) must be defined (fpga_sim.build does)"
#endif
#define COV_SIM_STR2(x) #x
#define COV_SIM_STR(x) COV_SIM_STR2(x)

static uint64_t main_time = 0;  // the simulation time, in the model's precision (ps)

double sc_time_stamp() { return static_cast<double>(main_time); }  // VL_TIME_Q()

extern "C" void vlog_startup_routines_bootstrap(void);

namespace {

// Value-change callbacks until none runs (they may write signals). True if any ran.
bool settle_value_callbacks() {
    bool called = VerilatedVpi::callValueCbs();
    bool again = called;
    while (again) again = VerilatedVpi::callValueCbs();
    return called;
}

void wrap_up() { VerilatedVpi::callCbs(cbEndOfSimulation); }

// The pointer to the top's public `clk` register (1 byte: a CData).
CData *clock_register() {
    const std::string scope = COV_SIM_STR(COV_SIM_TOP);  // the model is named "" (as cocotb's)
    const VerilatedScope *s = Verilated::threadContextp()->scopeFind(scope.c_str());
    VerilatedVar *var = s ? s->varFind("clk") : nullptr;
    if (!var || var->vltype() != VLVT_UINT8) {
        std::fprintf(stderr, "cov_sim_main: %s has no public 1-bit register clk; scopes:",
                     scope.c_str());
        if (const VerilatedScopeNameMap *scopes = Verilated::threadContextp()->scopeNameMap()) {
            for (const auto &entry : *scopes) std::fprintf(stderr, " %s", entry.first);
        }
        std::fprintf(stderr, "\n");
        std::exit(2);
    }
    return static_cast<CData *>(var->datap());
}

}  // namespace

int main(int argc, char **argv) {
    Verilated::commandArgs(argc, argv);
    std::unique_ptr<Vtop> top(new Vtop(""));
    Verilated::fatalOnVpiError(false);  // as cocotb's main: it would fail on systf
    CData *const clk = clock_register();

    vlog_startup_routines_bootstrap();
    Verilated::addExitCb([](void *) { wrap_up(); }, nullptr);
    VerilatedVpi::callCbs(cbStartOfSimulation);
    settle_value_callbacks();

    uint64_t period = 0;     // read after the first evaluation (a constant output)
    uint64_t next_edge = 0;  // the time of the next rising edge (0: not known yet)
    bool active = true;      // a callback ran since the last full slot
    while (!Verilated::gotFinish()) {
        const bool edge = next_edge != 0 && main_time == next_edge;
        const bool quiet = !active && VerilatedVpi::cbNextDeadline() > main_time;
        bool called = false;
        bool first = true;
        do {
            do {
                if (first && edge) *clk = 1;
                first = false;
                top->eval_step();
                VerilatedVpi::clearEvalNeeded();
                VerilatedVpi::doInertialPuts();
                called |= settle_value_callbacks();
            } while (VerilatedVpi::evalNeeded());
            if (quiet && !called) break;  // nothing registered a ReadWrite callback
            called |= VerilatedVpi::callCbs(cbReadWriteSynch);
            VerilatedVpi::doInertialPuts();
            called |= settle_value_callbacks();
        } while (VerilatedVpi::evalNeeded());
        top->eval_end_step();
        const bool skip = quiet && !called;  // no ReadOnly / NextSimTime callbacks either
        if (!skip) called |= VerilatedVpi::callCbs(cbReadOnlySynch);

        if (next_edge == 0) {
            period = top->clk_period_ps;
            if (period == 0) {
                std::fprintf(stderr, "cov_sim_main: clk_period_ps is 0\n");
                return 2;
            }
            next_edge = period;  // the first edge; clk is 0 from time 0
        } else if (edge) {
            next_edge += period;
        }
        // the next slot: the next edge or cocotb's next timed callback, whichever is first
        main_time = std::min<uint64_t>(next_edge, VerilatedVpi::cbNextDeadline());
        // (before NextSimTime: any callCbs() moves the timed callbacks now due out of the
        // queue cbNextDeadline() looks at)
        const bool timer_due = VerilatedVpi::cbNextDeadline() <= main_time;

        if (!skip) {
            called |= VerilatedVpi::callCbs(cbNextSimTime);
            called |= settle_value_callbacks();
        }
        if (!skip || timer_due) {  // e.g. a Timer that ends here
            if (VerilatedVpi::callCbs(cbAfterDelay)) {  // = callTimedCbs(), with its result
                settle_value_callbacks();
                called = true;
            }
        }
        active = called;
    }

    top->final();
    wrap_up();
    return Verilated::threadContextp()->errorCount() > 0 ? 1 : 0;
}
