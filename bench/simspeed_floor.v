`default_nettype none
// bench.engine_simspeed --floor: the harness's clock (fpga_sim/hdl/cov_sim_harness.v) around
// nothing but a counter, to time the simulation loop's own cost per cycle.
module simspeed_floor #(
    parameter integer CLK_PERIOD_PS = 8000
) (
    input  wire        rst,
    output wire [31:0] clk_period_ps,
    output reg  [31:0] count
);
    reg clk;
    initial begin
        clk = 1'b0;
        forever begin
            #(CLK_PERIOD_PS) clk = 1'b1;
            #0 clk = 1'b0;
        end
    end
    assign clk_period_ps = CLK_PERIOD_PS;
    always @(posedge clk) count <= rst ? 32'd0 : count + 32'd1;
endmodule
`default_nettype wire
