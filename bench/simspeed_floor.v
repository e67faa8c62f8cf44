`default_nettype none
// bench.engine_simspeed --floor: the harness's clock (fpga_sim/hdl/cov_sim_harness.v) around
// nothing but a counter, to time the simulation loop's own cost per cycle.
// Default: the harness's clock as it is, raised by its main loop (fpga_sim/hdl/cov_sim_main.cpp).
// SIMSPEED_TIMING_CLOCK: the clock the harness had before, a Verilog delay loop (Verilator
// --timing, cocotb's main loop), for the before / after figure.
module simspeed_floor #(
    parameter integer CLK_PERIOD_PS = 8000
) (
    input  wire        rst,
    output wire [31:0] clk_period_ps,
    output reg  [31:0] count
);
    reg clk;
`ifdef SIMSPEED_TIMING_CLOCK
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
    always @(posedge clk) count <= rst ? 32'd0 : count + 32'd1;
endmodule
`default_nettype wire
