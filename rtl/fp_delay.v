`default_nettype none
// fp_delay: valid/data delay line of STAGES registers (STAGES = 0: wires).
//
// Pads fp_mul / fp_add to the latency in fp_latency.vh when it is larger than
// the arithmetic pipeline needs; synthesis retiming can pull these registers
// into the arithmetic. Only valid is reset (synchronous); a data register loads
// only when the valid bit entering it is set.
module fp_delay #(
  parameter integer WIDTH  = 64,
  parameter integer STAGES = 0
) (
  input  wire             clk,
  input  wire             rst,
  input  wire             in_valid,
  input  wire [WIDTH-1:0] in_data,
  output wire             out_valid,
  output wire [WIDTH-1:0] out_data
);

  generate
    if (STAGES < 0 || WIDTH < 1) begin : g_bad_param
      $error("fp_delay: STAGES must be >= 0 (latency below the unit's pipeline depth?) and WIDTH >= 1");
    end else if (STAGES == 0) begin : g_none
      assign out_valid = in_valid;
      assign out_data  = in_data;
      wire unused_clk_rst = clk ^ rst;
    end else begin : g_regs
      genvar i;
      for (i = 0; i < STAGES; i = i + 1) begin : g_stage
        reg             v_q;
        reg [WIDTH-1:0] d_q;
        wire             v_in = (i == 0) ? in_valid : g_stage[(i == 0) ? 0 : i - 1].v_q;
        wire [WIDTH-1:0] d_in = (i == 0) ? in_data  : g_stage[(i == 0) ? 0 : i - 1].d_q;

        always @(posedge clk) begin
          if (rst) v_q <= 1'b0;
          else     v_q <= v_in;
        end

        always @(posedge clk) begin
          if (v_in) d_q <= d_in;
        end
      end
      assign out_valid = g_stage[STAGES-1].v_q;
      assign out_data  = g_stage[STAGES-1].d_q;
    end
  endgenerate

endmodule
`default_nettype wire
