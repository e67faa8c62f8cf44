`default_nettype none
// fp_add: pipelined IEEE-754 adder, y = round(a + b), round to nearest even,
// gradual underflow, canonical quiet NaN out. Subtraction: flip b's sign bit.
//
// Binary64 by default; EXP_W = 8, FRAC_W = 23 gives binary32 from the same code.
// One operation per clock: out_valid is in_valid delayed by exactly FP_ADD_LATENCY
// (fp_latency.vh) flip-flops and y is registered, so operands presented in
// cycle t are on y in cycle t + FP_ADD_LATENCY. Seven pipeline registers:
//
//   S1 compare/swap: order the operands by magnitude (one compare of the raw
//      encodings), special-case result, both exponent differences in parallel,
//      each clamped to the alignment range, then selected by the compare.
//   S2 align: right-shift the smaller significand into guard, round and sticky
//      bits; one-hot normalisation limit mask from the larger exponent.
//   S3 add + LZA: significand add or subtract (the result is never negative)
//      and, in parallel, the leading-zero anticipation vector.
//   S4, S5 count: leading-zero count of the anticipation vector capped by
//      the limit mask (the exponent stops at the subnormal one), split by a
//      register in the middle of the counter; exact-zero flag.
//   S6 normalise: left shift by the count, 1-place correction (the
//      anticipation is exact or one short), exponent.
//   S7 round: round to nearest even, pack, overflow to infinity, exact-zero
//      sign, special-case select. y is driven straight from this register.
//
// Why guard/round/sticky are enough: if the exponents differ by 2 or more the
// difference needs at most a 1-bit left shift; if they differ by 0 or 1 no bit
// reaches the sticky position and the result is exact.
//
// No signal is wider than 64 bits for binary64 (Verilator native words). Data
// registers load only when their stage holds a valid operation; only the valid
// bits are reset. If fp_latency.vh asks for more than seven cycles the extra
// cycles are delay registers on the output (fp_delay); fewer is an
// elaboration error.
module fp_add #(
  parameter integer EXP_W  = 11,
  parameter integer FRAC_W = 52
) (
  input  wire                  clk,
  input  wire                  rst,        // synchronous, active high: clears the valid pipeline
  input  wire                  in_valid,
  input  wire [EXP_W+FRAC_W:0] a,
  input  wire [EXP_W+FRAC_W:0] b,
  output wire                  out_valid,
  output wire [EXP_W+FRAC_W:0] y           // round(a + b)
);

  // fp_latency.vh declares the latencies of both units; this one uses only
  // FP_ADD_LATENCY, so the other is unused here by design.
  /* verilator lint_off UNUSEDPARAM */
  `include "fp_latency.vh"
  /* verilator lint_on UNUSEDPARAM */

  localparam integer DEPTH = 7;
  localparam integer W     = EXP_W + FRAC_W + 1;
  localparam integer MAN_W = FRAC_W + 1;           // significand with hidden bit
  localparam integer ALN_W = MAN_W + 2;            // aligned small operand: + guard, round
  localparam integer SUM_W = MAN_W + 4;            // carry, significand, guard, round, sticky
  localparam integer ASH_W = $clog2(ALN_W + 1);    // alignment shift, 0..2^ASH_W-1
  localparam integer LZ_W  = $clog2(SUM_W + 1);
  localparam integer ER_W  = EXP_W + 2;

  generate
    if (EXP_W < 3 || EXP_W > 11 || FRAC_W < 4 || FRAC_W > 52) begin : g_bad_format
      $error("fp_add: EXP_W must be 3..11 and FRAC_W 4..52");
    end
    if (FP_ADD_LATENCY < DEPTH) begin : g_bad_latency
      $error("fp_add: FP_ADD_LATENCY must be at least 7 (the pipeline depth)");
    end
  endgenerate

  localparam [W-1:0]     QNAN    = {1'b0, {EXP_W{1'b1}}, 1'b1, {(FRAC_W - 1){1'b0}}};

  // Valid pipeline: v_q[k] is high when stage S(k+1) holds an operation.
  reg [DEPTH-1:0] v_q;
  always @(posedge clk) begin
    if (rst) v_q <= {DEPTH{1'b0}};
    else     v_q <= {v_q[DEPTH-2:0], in_valid};
  end

  // Fields that ride along unchanged from S1 to S6, packed in one word per
  // stage: sign of the larger operand, sign of an exact zero, special case, NaN
  // result, sign of an infinite result, effective subtraction, larger exponent.
  localparam integer RD_W   = 6 + EXP_W;
  localparam integer RD_S   = RD_W - 1;
  localparam integer RD_ZS  = RD_W - 2;
  localparam integer RD_SP  = RD_W - 3;
  localparam integer RD_NAN = RD_W - 4;
  localparam integer RD_IS  = RD_W - 5;
  localparam integer RD_SUB = RD_W - 6;
  // (plain registers, not an array: Verilator copies these as single words)
  reg [RD_W-1:0] ride1_q, ride2_q, ride3_q, ride4_q, ride5_q, ride6_q;

  always @(posedge clk) begin
    if (v_q[0]) ride2_q <= ride1_q;
    if (v_q[1]) ride3_q <= ride2_q;
    if (v_q[2]) ride4_q <= ride3_q;
    if (v_q[3]) ride5_q <= ride4_q;
    if (v_q[4]) ride6_q <= ride5_q;
  end

  // ---------------------------------------------------------------------------
  // S1: unpack, compare/swap
  // ---------------------------------------------------------------------------
  wire              sa = a[W-1];
  wire              sb = b[W-1];
  wire [EXP_W-1:0]  xa = a[W-2:FRAC_W];
  wire [EXP_W-1:0]  xb = b[W-2:FRAC_W];
  wire [FRAC_W-1:0] fa = a[FRAC_W-1:0];
  wire [FRAC_W-1:0] fb = b[FRAC_W-1:0];

  wire a_x0 = ~|xa, a_x1 = &xa, a_f0 = ~|fa;
  wire b_x0 = ~|xb, b_x1 = &xb, b_f0 = ~|fb;

  wire a_nan = a_x1 & ~a_f0, a_inf = a_x1 & a_f0;
  wire b_nan = b_x1 & ~b_f0, b_inf = b_x1 & b_f0;

  // NaN in or inf - inf gives NaN; otherwise an infinity wins with its sign.
  wire res_nan   = a_nan | b_nan | (a_inf & b_inf & (sa ^ sb));
  wire inf_sign  = a_inf ? sa : sb;
  wire special_d = a_nan | b_nan | a_inf | b_inf;

  // Sign of an exact zero sum in round-to-nearest: -0 only for (-0) + (-0).
  wire zsign_d = sa & sb;

  // Subnormals: hidden bit 0 and the exponent of the smallest normal.
  wire [MAN_W-1:0] ma = {~a_x0, fa};
  wire [MAN_W-1:0] mb = {~b_x0, fb};
  wire [EXP_W-1:0] ea = xa | {{(EXP_W - 1){1'b0}}, a_x0};
  wire [EXP_W-1:0] eb = xb | {{(EXP_W - 1){1'b0}}, b_x0};

  // Magnitude order from the raw encodings; both exponent differences, each
  // clamped (shifts of ALN_W or more push everything into the sticky bit), are
  // computed in parallel with the compare.
  wire             swap  = b[W-2:0] > a[W-2:0];
  wire [EXP_W-1:0] d_ab  = ea - eb;
  wire [EXP_W-1:0] d_ba  = eb - ea;
  // Any shift of 2^ASH_W - 1 >= ALN_W or more has the same effect, so the clamp
  // is an OR of the high bits rather than a compare.
  wire [ASH_W-1:0] sh_ab = d_ab[ASH_W-1:0] | {ASH_W{|d_ab[EXP_W-1:ASH_W]}};
  wire [ASH_W-1:0] sh_ba = d_ba[ASH_W-1:0] | {ASH_W{|d_ba[EXP_W-1:ASH_W]}};

  reg [MAN_W-1:0] m_big1_q, m_small1_q;
  reg [ASH_W-1:0] ash1_q;

  always @(posedge clk) begin
    if (in_valid) begin
      ride1_q    <= {swap ? sb : sa, zsign_d, special_d, res_nan, inf_sign, sa ^ sb,
                       swap ? eb : ea};
      m_big1_q     <= swap ? mb : ma;
      m_small1_q   <= swap ? ma : mb;
      ash1_q       <= swap ? sh_ba : sh_ab;
    end
  end

  // ---------------------------------------------------------------------------
  // S2: align, limit mask
  // ---------------------------------------------------------------------------
  wire [ALN_W-1:0] small_ext  = {m_small1_q, 2'b00};
  wire [ALN_W-1:0] lost_mask  = ~({ALN_W{1'b1}} << ash1_q);
  wire [ALN_W:0]   small_al_d = {small_ext >> ash1_q, |(small_ext & lost_mask)};

  // Normalising by lz lowers the exponent e + 1 to e + 1 - lz; a one at bit
  // SUM_W-1-e caps lz at e so the exponent stops at 1 (subnormal range).
  localparam [SUM_W-1:0] LIMIT_TOP = {1'b1, {(SUM_W - 1){1'b0}}};
  wire [SUM_W-1:0] limit_d = LIMIT_TOP >> ride1_q[EXP_W-1:0];

  reg [MAN_W-1:0] m_big2_q;
  reg [ALN_W:0]   small_al2_q;
  reg [SUM_W-1:0] limit2_q;

  always @(posedge clk) begin
    if (v_q[0]) begin
      m_big2_q    <= m_big1_q;
      small_al2_q <= small_al_d;
      limit2_q    <= limit_d;
    end
  end

  // ---------------------------------------------------------------------------
  // S3: add / subtract, leading-zero anticipation
  // ---------------------------------------------------------------------------
  wire [SUM_W-1:0] big_ext    = {1'b0, m_big2_q, 3'b000};
  wire [SUM_W-1:0] small_ext2 = {1'b0, small_al2_q};
  wire             sub2       = ride2_q[RD_SUB];
  wire [SUM_W-1:0] sum_d      = sub2 ? big_ext - small_ext2 : big_ext + small_ext2;

  // For big - small (never negative) the highest set bit of
  //   f[i] = (a[i] ^ b[i]) & ~(~a[i-1] & b[i-1])
  // sits at the difference's leading one or one place above it (the first
  // differing bit, extended down a run of borrow bits a=0/b=1). An effective add
  // needs at most one place of normalisation (carry or not), so its predictor
  // is a constant top bit. The 1-place error is fixed after the shift in S6.
  wire [SUM_W-1:0] lza_x  = big_ext ^ small_ext2;
  wire [SUM_W-2:0] lza_bw = ~big_ext[SUM_W-2:0] & small_ext2[SUM_W-2:0];
  wire [SUM_W-1:0] lza_f  = sub2 ? (lza_x & ~{lza_bw, 1'b0}) :
                                     {1'b1, {(SUM_W - 1){1'b0}}};

  reg [SUM_W-1:0] sum3_q, lzin3_q;

  always @(posedge clk) begin
    if (v_q[1]) begin
      sum3_q  <= sum_d;
      lzin3_q <= lza_f | limit2_q;
    end
  end

  // ---------------------------------------------------------------------------
  // S4: leading-zero count, top half (register inside the counter); exact zero
  // ---------------------------------------------------------------------------
  localparam integer LZ_SPLIT = LZ_W / 2;
  wire [LZ_W-1:0] lz_d;
  fp_lzc #(.WIDTH(SUM_W), .SPLIT(LZ_SPLIT)) u_lzc (
    .clk(clk), .en_i(v_q[2]), .in_i(lzin3_q), .cnt_o(lz_d));

  reg [SUM_W-1:0] sum4_q;
  reg             zero4_q;

  always @(posedge clk) begin
    if (v_q[2]) begin
      sum4_q  <= sum3_q;
      zero4_q <= ~|sum3_q;
    end
  end

  // ---------------------------------------------------------------------------
  // S5: leading-zero count, bottom half
  // ---------------------------------------------------------------------------
  reg [SUM_W-1:0] sum5_q;
  reg [LZ_W-1:0]  lz5_q;
  reg             zero5_q;

  always @(posedge clk) begin
    if (v_q[3]) begin
      sum5_q  <= sum4_q;
      lz5_q   <= lz_d;
      zero5_q <= zero4_q;
    end
  end

  // ---------------------------------------------------------------------------
  // S6: normalise
  // ---------------------------------------------------------------------------
  // Shift by the anticipated count, then one more place if the MSB is still 0,
  // unless the count already reached the subnormal limit (count == e).
  wire [EXP_W-1:0] e5     = ride5_q[EXP_W-1:0];
  wire [SUM_W-1:0] norm_p = sum5_q << lz5_q;
  wire             fine   = ~norm_p[SUM_W-1] & ({{(EXP_W - LZ_W){1'b0}}, lz5_q} < e5);
  wire [SUM_W-1:0] norm   = fine ? {norm_p[SUM_W-2:0], 1'b0} : norm_p;
  wire [ER_W-1:0]  er_p   = {2'b00, e5} + {{(ER_W - 1){1'b0}}, 1'b1} -
                            {{(ER_W - LZ_W){1'b0}}, lz5_q};
  wire [ER_W-1:0]  er_d   = fine ? er_p - {{(ER_W - 1){1'b0}}, 1'b1} : er_p;

  reg             zero6_q, g6_q, st6_q;
  reg [ER_W-1:0]  er6_q;
  reg [MAN_W-1:0] m6_q;

  always @(posedge clk) begin
    if (v_q[4]) begin
      zero6_q <= zero5_q;
      er6_q   <= er_d;
      m6_q    <= norm[SUM_W-1:4];
      g6_q    <= norm[3];
      st6_q   <= |norm[2:0];
    end
  end

  // ---------------------------------------------------------------------------
  // S7: round, pack
  // ---------------------------------------------------------------------------
  wire [W-1:0] y_fin;
  fp_round #(
    .EXP_W (EXP_W),
    .FRAC_W(FRAC_W),
    .ER_W  (ER_W)
  ) u_round (
    .sign_i(ride6_q[RD_S]),
    .er_i  (er6_q),
    .m_i   (m6_q),
    .g_i   (g6_q),
    .st_i  (st6_q),
    .y_o   (y_fin)
  );

  wire [RD_W-1:0] rd6 = ride6_q;
  wire [W-1:0] special_y = rd6[RD_NAN] ? QNAN : {rd6[RD_IS], {EXP_W{1'b1}}, {FRAC_W{1'b0}}};
  // the exponent and operation fields are not needed any more
  wire unused_rd6 = rd6[RD_SUB] | (|rd6[EXP_W-1:0]);

  reg [W-1:0] y7_q;
  always @(posedge clk) begin
    if (v_q[5]) y7_q <= rd6[RD_SP] ? special_y :
                        zero6_q    ? {rd6[RD_ZS], {(W - 1){1'b0}}} : y_fin;
  end

  // ---------------------------------------------------------------------------
  // Output: optional extra delay up to FP_ADD_LATENCY
  // ---------------------------------------------------------------------------
  fp_delay #(
    .WIDTH (W),
    .STAGES(FP_ADD_LATENCY - DEPTH)
  ) u_delay (
    .clk      (clk),
    .rst      (rst),
    .in_valid (v_q[6]),
    .in_data  (y7_q),
    .out_valid(out_valid),
    .out_data (y)
  );

endmodule
`default_nettype wire
