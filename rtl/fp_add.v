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
//      encodings), both exponent differences in parallel, each clamped to the
//      alignment range, then selected by the borrow of the first.
//   S2 align: right-shift the smaller significand into guard, round and sticky
//      bits; one-hot normalisation limit mask from the larger exponent;
//      special case and NaN result from the ordered operands.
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
// Selects on data (the swap, add or subtract, the result case) are written as
// AND/OR masks or carry-ins rather than ?: on whole words: the same
// multiplexers in hardware, and no data-dependent host branch in the Verilator
// model (a mispredicted branch costs about as much as the stage's arithmetic).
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

  // Valid pipeline: v_q[k] is high when stage S(k+1) holds an operation.
  reg [DEPTH-1:0] v_q;
  always @(posedge clk) begin
    if (rst) v_q <= {DEPTH{1'b0}};
    else     v_q <= {v_q[DEPTH-2:0], in_valid};
  end

  // Fields that ride along unchanged, packed in one word per stage: sign of the
  // larger operand, effective subtraction, special case (an operand is inf or
  // NaN), NaN result, larger exponent. S1 registers only the sign, the
  // operation and the exponent; the two case flags are derived in S2 from the
  // ordered operands (see there) and join the word from ride2_q on.
  localparam integer RD1_W  = 2 + EXP_W;
  localparam integer RD_W   = 4 + EXP_W;
  localparam integer RD_S   = RD_W - 1;
  localparam integer RD_SUB = RD_W - 2;
  localparam integer RD_SP  = RD_W - 3;
  localparam integer RD_NAN = RD_W - 4;
  // (plain registers, not an array: Verilator copies these as single words)
  reg [RD1_W-1:0] ride1_q;
  reg [RD_W-1:0]  ride2_q, ride3_q, ride4_q, ride5_q, ride6_q;

  always @(posedge clk) begin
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

  wire a_x0 = ~|xa;
  wire b_x0 = ~|xb;

  // Subnormals: hidden bit 0 and the exponent of the smallest normal.
  wire [MAN_W-1:0] ma = {~a_x0, fa};
  wire [MAN_W-1:0] mb = {~b_x0, fb};
  wire [EXP_W-1:0] ea = xa | {{(EXP_W - 1){1'b0}}, a_x0};
  wire [EXP_W-1:0] eb = xb | {{(EXP_W - 1){1'b0}}, b_x0};

  // Magnitude order from the raw encodings; both exponent differences, each
  // clamped (shifts of ALN_W or more push everything into the sticky bit), are
  // computed in parallel with the compare.
  wire             swap  = b[W-2:0] > a[W-2:0];
  wire [EXP_W:0]   d_abw = {1'b0, ea} - {1'b0, eb};
  wire [EXP_W-1:0] d_ab  = d_abw[EXP_W-1:0];
  wire [EXP_W-1:0] d_ba  = eb - ea;
  // The shift and the larger exponent depend on the exponents only, so they
  // are selected by the borrow of ea - eb (eb > ea; equal exponents give the
  // same result either way) instead of by the full-width compare: the
  // 11-bit borrow is ready long before the 63-bit compare.
  wire             eb_gt = d_abw[EXP_W];
  // Any shift of 2^ASH_W - 1 >= ALN_W or more has the same effect, so the clamp
  // is an OR of the high bits rather than a compare.
  wire [ASH_W-1:0] sh_ab = d_ab[ASH_W-1:0] | {ASH_W{|d_ab[EXP_W-1:ASH_W]}};
  wire [ASH_W-1:0] sh_ba = d_ba[ASH_W-1:0] | {ASH_W{|d_ba[EXP_W-1:ASH_W]}};

  reg [MAN_W-1:0] m_big1_q, m_small1_q;
  reg [ASH_W-1:0] ash1_q;

  // The swap is written as AND/OR selects (the same 2:1 multiplexers in
  // hardware): the compare result is data, and a selected assignment of three
  // registers would become a host branch that the simulator mispredicts about
  // every other operation.
  wire [MAN_W-1:0] swm_m = {MAN_W{swap}};
  wire [EXP_W-1:0] swm_e = {EXP_W{eb_gt}};
  wire [ASH_W-1:0] swm_s = {ASH_W{eb_gt}};
  wire [MAN_W-1:0] mx    = ma ^ mb;
  wire [MAN_W-1:0] m_big_d   = ma ^ (mx & swm_m);
  wire [MAN_W-1:0] m_small_d = mb ^ (mx & swm_m);
  wire [EXP_W-1:0] e_big_d   = (ea & ~swm_e) | (eb & swm_e);
  wire [ASH_W-1:0] ash_d     = (sh_ab & ~swm_s) | (sh_ba & swm_s);
  wire             s_big_d   = (sa & ~swap) | (sb & swap);

  always @(posedge clk) begin
    if (in_valid) begin
      ride1_q    <= {s_big_d, sa ^ sb, e_big_d};
      m_big1_q   <= m_big_d;
      m_small1_q <= m_small_d;
      ash1_q     <= ash_d;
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

  // Special cases from the ordered operands: the order is by encoding, so an
  // infinity or NaN operand is always the larger one. Special: the larger
  // exponent is all ones. NaN result: the larger operand is a NaN, or it is an
  // infinity and so is the smaller (same exponent, alignment shift 0; its
  // fraction cannot exceed the larger's zero fraction) in an effective
  // subtraction (inf - inf). Otherwise the result is the larger infinity.
  wire sp_d  = &ride1_q[EXP_W-1:0];
  wire nan_d = sp_d & ((|m_big1_q[FRAC_W-1:0]) | (ride1_q[RD1_W-2] & ~|ash1_q));

  reg [MAN_W-1:0] m_big2_q;
  reg [ALN_W:0]   small_al2_q;
  reg [SUM_W-1:0] limit2_q;

  always @(posedge clk) begin
    if (v_q[0]) begin
      m_big2_q    <= m_big1_q;
      small_al2_q <= small_al_d;
      limit2_q    <= limit_d;
      ride2_q     <= {ride1_q[RD1_W-1:EXP_W], sp_d, nan_d, ride1_q[EXP_W-1:0]};
    end
  end

  // ---------------------------------------------------------------------------
  // S3: add / subtract, leading-zero anticipation
  // ---------------------------------------------------------------------------
  wire [SUM_W-1:0] big_ext    = {1'b0, m_big2_q, 3'b000};
  wire [SUM_W-1:0] small_ext2 = {1'b0, small_al2_q};
  wire             sub2       = ride2_q[RD_SUB];
  // Adder/subtractor big + (small ^ sub) + sub, no select on the operation:
  // the carry-in rides in an extra low bit (1 + sub carries out of it exactly
  // when sub is set), so it is one SUM_W+1-bit adder (one carry chain).
  wire [SUM_W-1:0] sub_m      = {SUM_W{sub2}};
  wire [SUM_W:0]   sum_c      = {big_ext, 1'b1} + {small_ext2 ^ sub_m, sub2};
  wire [SUM_W-1:0] sum_d      = sum_c[SUM_W:1];
  wire unused_sum_c = sum_c[0];

  // For big - small (never negative) the highest set bit of
  //   f[i] = (a[i] ^ b[i]) & ~(~a[i-1] & b[i-1])
  // sits at the difference's leading one or one place above it (the first
  // differing bit, extended down a run of borrow bits a=0/b=1). An effective add
  // needs at most one place of normalisation (carry or not), so its predictor
  // is a constant top bit. The 1-place error is fixed after the shift in S6.
  wire [SUM_W-1:0] lza_x  = big_ext ^ small_ext2;
  wire [SUM_W-2:0] lza_bw = ~big_ext[SUM_W-2:0] & small_ext2[SUM_W-2:0];
  wire [SUM_W-1:0] lza_f  = (lza_x & ~{lza_bw, 1'b0} & sub_m) |
                            ({1'b1, {(SUM_W - 1){1'b0}}} & ~sub_m);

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
  wire [SUM_W-1:0] norm   = norm_p << fine;
  wire [ER_W-1:0]  er_p   = {2'b00, e5} + {{(ER_W - 1){1'b0}}, 1'b1} -
                            {{(ER_W - LZ_W){1'b0}}, lz5_q};
  wire [ER_W-1:0]  er_d   = fine ? er_p - {{(ER_W - 1){1'b0}}, 1'b1} : er_p;

  // Significand, guard and sticky in one register word (one copy per cycle).
  reg             zero6_q;
  reg [ER_W-1:0]  er6_q;
  reg [MAN_W+1:0] mgs6_q;

  always @(posedge clk) begin
    if (v_q[4]) begin
      zero6_q <= zero5_q;
      er6_q   <= er_d;
      mgs6_q  <= {norm[SUM_W-1:3], |norm[2:0]};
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
    .m_i   (mgs6_q[MAN_W+1:2]),
    .g_i   (mgs6_q[1]),
    .st_i  (mgs6_q[0]),
    .y_o   (y_fin)
  );

  wire [RD_W-1:0] rd6 = ride6_q;
  // the exponent field is not needed any more
  wire unused_rd6 = |rd6[EXP_W-1:0];

  // Result select without a 64-bit multiplexer chain: the finite result is
  // masked off for a special case or an exact zero, and those results are
  // composed from their few non-zero bits (sign, exponent ones, quiet bit).
  wire         sp6    = rd6[RD_SP];
  wire         fin6   = ~sp6 & ~zero6_q;
  // Signs: an infinite result has the larger operand's sign; an exact zero sum
  // is -0 only for (-0) + (-0) (effective addition of two negative zeros, both
  // the larger operand's sign), else +0; the canonical NaN is positive.
  wire         sgn_o  = rd6[RD_S] & (sp6 ? ~rd6[RD_NAN] : ~rd6[RD_SUB] & zero6_q);
  wire [W-1:0] other6 = {sgn_o, {EXP_W{sp6}}, rd6[RD_NAN], {(FRAC_W - 1){1'b0}}};
  wire [W-1:0] y7_d   = (y_fin & {W{fin6}}) | other6;

  reg [W-1:0] y7_q;
  always @(posedge clk) begin
    if (v_q[5]) y7_q <= y7_d;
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
