`default_nettype none
// bench.engine_simspeed --floor: the harness's clock (fpga_sim/hdl/cov_sim_clock.vh) around
// nothing but a counter, to time the simulation loop's own cost per cycle.
// Default: the harness's clock as it is, raised by its main loop (fpga_sim/hdl/cov_sim_main.cpp).
// COV_SIM_TIMING_CLOCK: the clock the harness had before, a Verilog delay loop (Verilator
// --timing, cocotb's main loop), for the before / after figure.
module simspeed_floor #(
    parameter integer CLK_PERIOD_PS = 8000
) (
    input  wire        rst,
    output wire [31:0] clk_period_ps,
    output reg  [31:0] count
);
    `include "cov_sim_clock.vh"
    always @(posedge clk) count <= rst ? 32'd0 : count + 32'd1;
endmodule
`default_nettype wire
