`default_nettype none
// cov_engine_lanes: ROWS x COLS binary64 multiply-accumulate lanes.
//
// Lane (r, c) has index L = c*ROWS + r and its own operand words a_i[L],
// b_i[L] (registered by the caller, one register per lane). At the issue cycle
// the lane multiplies a_i[L] by b_i[L] (fp_mul issues only for lanes in mask_i,
// and not on a bypass step). FP_MUL_LATENCY cycles later the lane's fp_add gets
//     x = first ? +0.0 : its own output of this cycle
//     y = bypass ? byp_data_i[L] : the product
// i.e. acc = round(acc + round(a * b)), not fused. The caller interleaves
// FP_ADD_LATENCY independent chains so that the adder output of this cycle is
// the previous partial sum of the chain whose next term arrives now; a chain's
// terms are never reordered. res_o is the adder output (the finished chain
// value FP_ADD_LATENCY cycles after its last add went in).
//
// The first / bypass / mask delay lines are kept per lane, so no control
// register drives more than one lane's 64-bit selects.
module cov_engine_lanes #(
  parameter integer ROWS = 6,
  parameter integer COLS = 6
) (
  input  wire                       clk,
  input  wire                       rst,

  // issue stage
  input  wire                       valid_i,
  input  wire [ROWS*COLS-1:0]       mask_i,
  input  wire                       first_i,
  input  wire                       byp_i,
  input  wire [ROWS*COLS*64-1:0]    a_i,
  input  wire [ROWS*COLS*64-1:0]    b_i,

  // adder input stage (FP_MUL_LATENCY cycles after issue)
  input  wire [ROWS*COLS*64-1:0]    byp_data_i,

  output wire [ROWS*COLS*64-1:0]    res_o
);

  /* verilator lint_off UNUSEDPARAM */
  `include "fp_latency.vh"
  /* verilator lint_on UNUSEDPARAM */

  localparam integer LANES = ROWS * COLS;
  localparam integer LM    = FP_MUL_LATENCY;

  generate
    if ((ROWS < 1) || (ROWS > 6) || (COLS < 1) || (COLS > 6)) begin : g_bad
      $error("cov_engine_lanes: ROWS and COLS must be in 1 .. 6");
    end
  endgenerate

  genvar l;
  generate
    for (l = 0; l < LANES; l = l + 1) begin : g_lane
      // control delayed to the adder input stage, per lane
      reg [LM-1:0] mask_d, first_d, byp_d;
      wire mul_v = valid_i && mask_i[l] && !byp_i;
      always @(posedge clk) begin
        if (rst) begin
          mask_d <= {LM{1'b0}};
        end else begin
          mask_d <= (LM > 1) ? {mask_d[LM-2:0], valid_i && mask_i[l]} : {LM{valid_i && mask_i[l]}};
        end
        first_d <= (LM > 1) ? {first_d[LM-2:0], first_i} : {LM{first_i}};
        byp_d   <= (LM > 1) ? {byp_d[LM-2:0], byp_i} : {LM{byp_i}};
      end

      wire [63:0] prod;
      wire [63:0] sum;
      wire        prod_valid;
      wire        sum_valid;

      fp_mul #(.EXP_W(11), .FRAC_W(52)) u_mul (
        .clk       (clk),
        .rst       (rst),
        .in_valid  (mul_v),
        .a         (a_i[l*64 +: 64]),
        .b         (b_i[l*64 +: 64]),
        .out_valid (prod_valid),
        .y         (prod)
      );

      wire [63:0] x = first_d[LM-1] ? 64'd0 : sum;
      wire [63:0] y = byp_d[LM-1] ? byp_data_i[l*64 +: 64] : prod;

      fp_add #(.EXP_W(11), .FRAC_W(52)) u_add (
        .clk       (clk),
        .rst       (rst),
        .in_valid  (mask_d[LM-1]),
        .a         (x),
        .b         (y),
        .out_valid (sum_valid),
        .y         (sum)
      );

      assign res_o[l*64 +: 64] = sum;
      wire unused_valid = prod_valid ^ sum_valid;
    end
  endgenerate

endmodule
`default_nettype wire
