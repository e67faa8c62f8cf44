`default_nettype none
// cov_engine_lanes: ROWS x COLS binary64 multiply-accumulate lanes.
//
// Lane (r, c) has index L = c*ROWS + r and its own operand words a_i[L],
// b_i[L] (registered by the caller, one register per lane). At the issue cycle
// the lane multiplies a_i[L] by b_i[L] (fp_mul issues only for lanes in mask_i,
// and not on a bypass step). FP_MUL_LATENCY cycles later the lane loads its
// adder input registers
//     x_q = first ? +0.0 : its own adder output of this cycle
//     y_q = bypass ? byp_data_i[L] : the product
// and fp_add takes them in the next cycle: acc = round(acc + round(a * b)),
// not fused. The input registers keep the selects out of fp_add's first stage
// (its compare / swap then starts at a flip-flop, as in fp_add_io), at the
// price of one cycle in the accumulation loop: a chain's next term must meet
// its partial sum G = FP_ADD_LATENCY + 1 cycles after the previous one. The
// caller interleaves G independent chains so that the adder output of this
// cycle is the previous partial sum of the chain whose next term arrives now;
// a chain's terms are never reordered. res_o is the adder output (the finished
// chain value G cycles after its last product was loaded).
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

  // loaded into the adder input register FP_MUL_LATENCY cycles after issue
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

      // adder input registers (the accumulation loop's extra cycle, see above);
      // +0.0 as a synchronous clear of x_q
      reg [63:0] x_q, y_q;
      reg        add_v_q;
      always @(posedge clk) begin
        if (rst) add_v_q <= 1'b0;
        else     add_v_q <= mask_d[LM-1];
        if (first_d[LM-1]) x_q <= 64'd0;
        else               x_q <= sum;
        y_q <= byp_d[LM-1] ? byp_data_i[l*64 +: 64] : prod;
      end

      fp_add #(.EXP_W(11), .FRAC_W(52)) u_add (
        .clk       (clk),
        .rst       (rst),
        .in_valid  (add_v_q),
        .a         (x_q),
        .b         (y_q),
        .out_valid (sum_valid),
        .y         (sum)
      );

      assign res_o[l*64 +: 64] = sum;
      wire unused_valid = prod_valid ^ sum_valid;
    end
  endgenerate

endmodule
`default_nettype wire
