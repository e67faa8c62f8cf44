// The sim harness's clock (simulation only), included in the body of a module that has a
// parameter CLK_PERIOD_PS and an output wire [31:0] clk_period_ps: the harness
// (cov_sim_harness.v) and the two models that test and time this clock alone
// (tests/bridge/clock_probe.v, bench/simspeed_floor.v), so that all three run the same one.
//
// clk is a public register that the simulator's main loop (cov_sim_main.cpp) sets to 1 every
// CLK_PERIOD_PS; it falls again by a non-blocking assignment of that rising edge, so one
// evaluation of the model is one cycle (cov_sim_harness.v, "Clock").
//
// COV_SIM_TIMING_CLOCK: the clock the harness had before, a Verilog delay loop for cocotb's
// own main loop (Verilator --timing), only for the test and the benchmark that compare the two.
    reg clk;
`ifdef COV_SIM_TIMING_CLOCK
    initial begin
        clk = 1'b0;
        forever #(CLK_PERIOD_PS) clk = 1'b1;
    end
`else
    initial clk = 1'b0;
`endif
    /* verilator lint_off MULTIDRIVEN */
    always @(posedge clk) clk <= 1'b0;
    /* verilator lint_on MULTIDRIVEN */
    assign clk_period_ps = CLK_PERIOD_PS;
