// cov_engine_lanes: ROWS x COLS binary64 multiply-accumulate lanes.
//
// Lane (r, c) has index c*ROWS + r. At the issue cycle every lane multiplies
// the row operand a_i[r] by the column operand b_i[c] (fp_mul issues only for
// lanes in mask_i, and not on a bypass step). FP_MUL_LATENCY cycles later the
// lane's fp_add gets
//     x = first ? +0.0 : its own output of this cycle
//     y = bypass ? byp_data_i[lane] : the product
// i.e. acc = round(acc + round(a * b)), not fused. The caller interleaves
// FP_ADD_LATENCY independent chains so that the adder output of this cycle is
// the previous partial sum of the chain whose next term arrives now; a chain's
// terms are never reordered. res_o is the adder output (the finished chain
// value FP_ADD_LATENCY cycles after its last add went in).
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
  input  wire [ROWS*64-1:0]         a_i,
  input  wire [COLS*64-1:0]         b_i,

  // adder input stage (FP_MUL_LATENCY cycles after issue)
  input  wire [ROWS*COLS*64-1:0]    byp_data_i,

  output wire [ROWS*COLS*64-1:0]    res_o
);

  /* verilator lint_off UNUSEDPARAM */
  `include "fp_latency.vh"
  /* verilator lint_on UNUSEDPARAM */

  localparam integer LANES = ROWS * COLS;

  // control delayed to the adder input stage
  reg [LANES-1:0] mask_d  [0:FP_MUL_LATENCY-1];
  reg             first_d [0:FP_MUL_LATENCY-1];
  reg             byp_d   [0:FP_MUL_LATENCY-1];
  integer s;
  always @(posedge clk) begin
    if (rst) begin
      for (s = 0; s < FP_MUL_LATENCY; s = s + 1) begin
        mask_d[s]  <= {LANES{1'b0}};
        first_d[s] <= 1'b0;
        byp_d[s]   <= 1'b0;
      end
    end else begin
      mask_d[0]  <= valid_i ? mask_i : {LANES{1'b0}};
      first_d[0] <= first_i;
      byp_d[0]   <= byp_i;
      for (s = 1; s < FP_MUL_LATENCY; s = s + 1) begin
        mask_d[s]  <= mask_d[s-1];
        first_d[s] <= first_d[s-1];
        byp_d[s]   <= byp_d[s-1];
      end
    end
  end

  wire [LANES-1:0] add_mask  = mask_d[FP_MUL_LATENCY-1];
  wire             add_first = first_d[FP_MUL_LATENCY-1];
  wire             add_byp   = byp_d[FP_MUL_LATENCY-1];

  genvar r, c;
  generate
    for (c = 0; c < COLS; c = c + 1) begin : g_col
      for (r = 0; r < ROWS; r = r + 1) begin : g_row
        localparam integer L = c * ROWS + r;
        wire [63:0] prod;
        wire [63:0] sum;
        wire        prod_valid;
        wire        sum_valid;

        fp_mul #(.EXP_W(11), .FRAC_W(52)) u_mul (
          .clk       (clk),
          .rst       (rst),
          .in_valid  (valid_i && mask_i[L] && !byp_i),
          .a         (a_i[r*64 +: 64]),
          .b         (b_i[c*64 +: 64]),
          .out_valid (prod_valid),
          .y         (prod)
        );

        wire [63:0] x = add_first ? 64'd0 : sum;
        wire [63:0] y = add_byp ? byp_data_i[L*64 +: 64] : prod;

        fp_add #(.EXP_W(11), .FRAC_W(52)) u_add (
          .clk       (clk),
          .rst       (rst),
          .in_valid  (add_mask[L]),
          .a         (x),
          .b         (y),
          .out_valid (sum_valid),
          .y         (sum)
        );

        assign res_o[L*64 +: 64] = sum;
        wire unused_valid = prod_valid ^ sum_valid;
      end
    end
  endgenerate

endmodule
