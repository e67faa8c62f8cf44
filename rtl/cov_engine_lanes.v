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
// Control delay lines: valid and the lane mask, first and bypass travel the first
// LM - 1 stages as one shared register each (a LANES-bit vector for the mask); the
// last stage is a register per lane, so no control register drives more than one
// lane's 64-bit selects and enables.
//
// Valid-gated enables: x_q / y_q load only for a lane whose mask bit is set at the
// adder input stage (an idle or masked-off lane keeps its registers: no switching
// on silicon, no evaluation in Verilator; x_q's +0.0 clear alone also acts on a
// masked-off lane, as a plain synchronous reset); fp_add then sees the held
// operands with in_valid low. A masked-off lane's res_o is don't-care (every consumer selects by
// the same tile mask).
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

  // shared stages 1 .. LM - 1 (stage s at bit s - 1, the mask at [(s-1)*LANES +: LANES])
  localparam integer SH = (LM > 1) ? LM - 1 : 1;
  reg [SH-1:0]       first_sh, byp_sh;
  reg [SH*LANES-1:0] mask_sh;
  wire [LANES-1:0]   m_in = valid_i ? mask_i : {LANES{1'b0}};
  // what the per-lane last stage loads: stage LM - 1 (or the issue stage, LM = 1)
  wire               first_pre = (LM > 1) ? first_sh[SH-1] : first_i;
  wire               byp_pre   = (LM > 1) ? byp_sh[SH-1] : byp_i;
  wire [LANES-1:0]   mask_pre  = (LM > 1) ? mask_sh[(SH-1)*LANES +: LANES] : m_in;
  generate
    if (LM > 2) begin : g_sh
      always @(posedge clk) begin
        if (rst) mask_sh <= {(SH * LANES){1'b0}};
        else     mask_sh <= {mask_sh[(SH-1)*LANES-1:0], m_in};
        first_sh <= {first_sh[SH-2:0], first_i};
        byp_sh   <= {byp_sh[SH-2:0], byp_i};
      end
    end else begin : g_sh1
      // LM = 2: one shared stage; LM = 1: none (the registers are unused)
      always @(posedge clk) begin
        if (rst) mask_sh <= {LANES{1'b0}};
        else     mask_sh <= m_in;
        first_sh <= first_i;
        byp_sh   <= byp_i;
      end
    end
  endgenerate

  genvar l;
  generate
    for (l = 0; l < LANES; l = l + 1) begin : g_lane
      // the adder-input stage control of this lane
      // (first_q and byp_q load the same value in every lane: keep stops
      // Yosys's opt_merge from folding them back into one register that drives
      // every lane's 64-bit selects)
      reg  mask_q, first_q, byp_q;
      always @(posedge clk) begin
        if (rst) mask_q <= 1'b0;
        else     mask_q <= mask_pre[l];
      end
      (* keep *)
      always @(posedge clk) begin
        first_q <= first_pre;
        byp_q   <= byp_pre;
      end
      wire mul_v = valid_i && mask_i[l] && !byp_i;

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

      // adder input registers (the accumulation loop's extra cycle, see above),
      // loaded only when the lane has a term; +0.0 as a synchronous clear of x_q
      reg [63:0] x_q, y_q;
      reg        add_v_q;
      always @(posedge clk) begin
        if (rst) add_v_q <= 1'b0;
        else     add_v_q <= mask_q;
        // (the clear does not wait for the enable: it maps onto the flip-flops'
        // synchronous reset, which has priority over their clock enable)
        if (first_q)     x_q <= 64'd0;
        else if (mask_q) x_q <= sum;
        if (mask_q) y_q <= byp_q ? byp_data_i[l*64 +: 64] : prod;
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
