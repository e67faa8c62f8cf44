`default_nettype none
// tests/bridge/test_bridge_main_loop.py: the sim harness's clock (fpga_sim/hdl/cov_sim_clock.vh)
// around a counter and a toggle, to compare the harness's main loop (fpga_sim/hdl/cov_sim_main.cpp)
// with cocotb's own main loop and a Verilog delay-loop clock (COV_SIM_TIMING_CLOCK, --timing).
module clock_probe #(
    parameter integer CLK_PERIOD_PS = 8000
) (
    input  wire        rst,
    input  wire [7:0]  every,   // tick toggles every `every` cycles (0: never)
    output wire [31:0] clk_period_ps,
    output reg  [31:0] count,   // cycles since reset
    output reg         tick,
    output reg  [7:0]  phase
);
    `include "cov_sim_clock.vh"
    always @(posedge clk) begin
        if (rst) begin
            count <= 32'd0;
            tick <= 1'b0;
            phase <= 8'd0;
        end else begin
            count <= count + 32'd1;
            if (every != 8'd0 && phase + 8'd1 >= every) begin
                phase <= 8'd0;
                tick <= ~tick;
            end else begin
                phase <= phase + 8'd1;
            end
        end
    end
endmodule
`default_nettype wire
