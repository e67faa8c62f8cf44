// fp_add: pipelined IEEE-754 adder, y = round(a + b), round to nearest even,
// gradual underflow, canonical quiet NaN out. Subtraction: flip b's sign bit.
//
// Binary64 by default; EXP_W = 8, FRAC_W = 23 gives binary32 from the same code.
// One operation per clock: out_valid is in_valid delayed by exactly FP_ADD_LATENCY
// (fp_latency.vh) flip-flops and y is registered, so operands presented in
// cycle t are on y in cycle t + FP_ADD_LATENCY. The four pipeline registers are:
//
//   S1 compare/swap + align: order the operands by magnitude, special-case
//      result, right-shift the smaller significand by the exponent difference
//      into guard, round and sticky bits; one-hot normalisation limit mask.
//   S2 add + LZA/LZC: significand add or subtract (the result is never
//      negative) and, in parallel, leading-zero anticipation from the operands
//      and its count; the limit mask from S1 caps the count so the exponent
//      stops at the subnormal one. (Counting the sum itself after
//      the carry chain, or next to the shifter, was the critical path in a
//      trial ECP5 place and route.)
//   S3 normalise: left shift by the anticipated count, 1-place correction.
//   S4 round: round to nearest even, pack, overflow to infinity, exact-zero
//      sign, special-case select. y is driven straight from this register.
//
// Why guard/round/sticky are enough: if the exponents differ by 2 or more the
// difference needs at most a 1-bit left shift; if they differ by 0 or 1 no bit
// reaches the sticky position and the result is exact.
//
// If fp_latency.vh asks for more than four cycles the extra cycles are plain
// delay registers on the output (retiming material); fewer than four is an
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

  localparam integer W     = EXP_W + FRAC_W + 1;
  localparam integer MAN_W = FRAC_W + 1;           // significand with hidden bit
  localparam integer ALN_W = MAN_W + 2;            // aligned small operand: + guard, round
  localparam integer SUM_W = MAN_W + 4;            // carry, significand, guard, round, sticky
  localparam integer ASH_W = $clog2(ALN_W + 1);    // alignment shift, 0..ALN_W
  localparam integer LZ_W  = $clog2(SUM_W + 1);
  localparam integer ER_W  = EXP_W + 2;

  localparam [EXP_W-1:0] ALN_MAX = ALN_W[EXP_W-1:0];
  localparam [W-1:0]     QNAN    = {1'b0, {EXP_W{1'b1}}, 1'b1, {(FRAC_W - 1){1'b0}}};

  // ---------------------------------------------------------------------------
  // S1: unpack, compare/swap, align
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
  wire [W-1:0] special_y_d = res_nan ? QNAN : {inf_sign, {EXP_W{1'b1}}, {FRAC_W{1'b0}}};

  // Sign of an exact zero sum in round-to-nearest: -0 only for (-0) + (-0).
  wire zsign_d = sa & sb;

  // Subnormals: hidden bit 0 and the exponent of the smallest normal.
  wire [MAN_W-1:0] ma = {~a_x0, fa};
  wire [MAN_W-1:0] mb = {~b_x0, fb};
  wire [EXP_W-1:0] ea = xa | {{(EXP_W - 1){1'b0}}, a_x0};
  wire [EXP_W-1:0] eb = xb | {{(EXP_W - 1){1'b0}}, b_x0};

  // Magnitude order from the raw encodings; both exponent differences are
  // computed in parallel with the compare.
  wire             swap    = b[W-2:0] > a[W-2:0];
  wire [EXP_W-1:0] d_ab    = ea - eb;
  wire [EXP_W-1:0] d_ba    = eb - ea;
  wire [EXP_W-1:0] d       = swap ? d_ba : d_ab;
  wire             s_big   = swap ? sb : sa;
  wire [EXP_W-1:0] e_big   = swap ? eb : ea;
  wire [MAN_W-1:0] m_big   = swap ? mb : ma;
  wire [MAN_W-1:0] m_small = swap ? ma : mb;

  // Shifts of ALN_W or more push everything into the sticky bit.
  wire [ASH_W-1:0] ash       = (d > ALN_MAX) ? ALN_MAX[ASH_W-1:0] : d[ASH_W-1:0];
  wire [ALN_W-1:0] small_ext = {m_small, 2'b00};
  wire [ALN_W-1:0] lost_mask = ~({ALN_W{1'b1}} << ash);
  wire [ALN_W:0]   small_al_d = {small_ext >> ash, |(small_ext & lost_mask)};

  // Normalising by lz lowers the exponent e + 1 to e + 1 - lz; a one at bit
  // SUM_W-1-e caps lz at e so the exponent stops at 1 (subnormal range).
  // Decoded from both exponents here, off the S2 path into the LZC.
  localparam [SUM_W-1:0] LIMIT_TOP = {1'b1, {(SUM_W - 1){1'b0}}};
  wire [SUM_W-1:0] limit_a = LIMIT_TOP >> ea;
  wire [SUM_W-1:0] limit_b = LIMIT_TOP >> eb;
  wire [SUM_W-1:0] limit_d = swap ? limit_b : limit_a;

  reg             v1_q;
  reg             s1_q, sub1_q, zsign1_q, special1_q;
  reg [W-1:0]     special_y1_q;
  reg [EXP_W-1:0] e1_q;
  reg [MAN_W-1:0] m_big1_q;
  reg [ALN_W:0]   small_al1_q;
  reg [SUM_W-1:0] limit1_q;

  always @(posedge clk) begin
    if (rst) v1_q <= 1'b0;
    else     v1_q <= in_valid;
  end

  // Data registers need no reset: they are only looked at together with valid.
  always @(posedge clk) begin
    s1_q         <= s_big;
    sub1_q       <= sa ^ sb;
    zsign1_q     <= zsign_d;
    special1_q   <= special_d;
    special_y1_q <= special_y_d;
    e1_q         <= e_big;
    m_big1_q     <= m_big;
    small_al1_q  <= small_al_d;
    limit1_q     <= limit_d;
  end

  // ---------------------------------------------------------------------------
  // S2: add / subtract
  // ---------------------------------------------------------------------------
  wire [SUM_W-1:0] big_ext   = {1'b0, m_big1_q, 3'b000};
  wire [SUM_W-1:0] small_ext2 = {1'b0, small_al1_q};
  wire [SUM_W-1:0] sum_d     = sub1_q ? big_ext - small_ext2 : big_ext + small_ext2;

  // Leading-zero anticipation, in parallel with the carry chain: for big - small
  // (never negative) the highest set bit of
  //   f[i] = (a[i] ^ b[i]) & ~(~a[i-1] & b[i-1])
  // sits at the difference's leading one or one place above it (the first
  // differing bit, extended down a run of borrow bits a=0/b=1). An effective add
  // needs at most one place of normalisation (carry or not), so its predictor
  // is a constant top bit. The 1-place error is fixed after the shift in S3.
  wire [SUM_W-1:0] lza_x  = big_ext ^ small_ext2;
  wire [SUM_W-2:0] lza_bw = ~big_ext[SUM_W-2:0] & small_ext2[SUM_W-2:0];
  wire [SUM_W-1:0] lza_f  = sub1_q ? (lza_x & ~{lza_bw, 1'b0}) :
                                     {1'b1, {(SUM_W - 1){1'b0}}};

  wire [LZ_W-1:0] lz_d;
  fp_lzc #(.WIDTH(SUM_W)) u_lzc (.in_i(lza_f | limit1_q), .cnt_o(lz_d));

  reg             v2_q;
  reg             s2_q, zsign2_q, special2_q, zero2_q;
  reg [W-1:0]     special_y2_q;
  reg [EXP_W-1:0] e2_q;
  reg [SUM_W-1:0] sum2_q;
  reg [LZ_W-1:0]  lz2_q;

  always @(posedge clk) begin
    if (rst) v2_q <= 1'b0;
    else     v2_q <= v1_q;
  end

  always @(posedge clk) begin
    s2_q         <= s1_q;
    zsign2_q     <= zsign1_q;
    special2_q   <= special1_q;
    special_y2_q <= special_y1_q;
    e2_q         <= e1_q;
    sum2_q       <= sum_d;
    lz2_q        <= lz_d;
    zero2_q      <= ~|sum_d;
  end

  // ---------------------------------------------------------------------------
  // S3: normalise
  // ---------------------------------------------------------------------------
  // Shift by the anticipated count, then one more place if the MSB is still 0,
  // unless the count already reached the subnormal limit (count == e).
  wire [SUM_W-1:0] norm_p = sum2_q << lz2_q;
  wire             fine   = ~norm_p[SUM_W-1] & ({{(EXP_W - LZ_W){1'b0}}, lz2_q} < e2_q);
  wire [SUM_W-1:0] norm   = fine ? {norm_p[SUM_W-2:0], 1'b0} : norm_p;
  wire [ER_W-1:0]  er_p   = {2'b00, e2_q} + {{(ER_W - 1){1'b0}}, 1'b1} -
                            {{(ER_W - LZ_W){1'b0}}, lz2_q};
  wire [ER_W-1:0]  er_d   = fine ? er_p - {{(ER_W - 1){1'b0}}, 1'b1} : er_p;

  reg             v3_q;
  reg             s3_q, zsign3_q, special3_q, zero3_q, g3_q, st3_q;
  reg [W-1:0]     special_y3_q;
  reg [ER_W-1:0]  er3_q;
  reg [MAN_W-1:0] m3_q;

  always @(posedge clk) begin
    if (rst) v3_q <= 1'b0;
    else     v3_q <= v2_q;
  end

  always @(posedge clk) begin
    s3_q         <= s2_q;
    zsign3_q     <= zsign2_q;
    special3_q   <= special2_q;
    special_y3_q <= special_y2_q;
    zero3_q      <= zero2_q;
    er3_q        <= er_d;
    m3_q         <= norm[SUM_W-1:4];
    g3_q         <= norm[3];
    st3_q        <= |norm[2:0];
  end

  // ---------------------------------------------------------------------------
  // S4: round, pack
  // ---------------------------------------------------------------------------
  wire [W-1:0] y_fin;
  fp_round #(
    .EXP_W (EXP_W),
    .FRAC_W(FRAC_W),
    .ER_W  (ER_W)
  ) u_round (
    .sign_i(s3_q),
    .er_i  (er3_q),
    .m_i   (m3_q),
    .g_i   (g3_q),
    .st_i  (st3_q),
    .y_o   (y_fin)
  );

  reg         v4_q;
  reg [W-1:0] y4_q;

  always @(posedge clk) begin
    if (rst) v4_q <= 1'b0;
    else     v4_q <= v3_q;
  end

  always @(posedge clk) begin
    y4_q <= special3_q ? special_y3_q :
            zero3_q    ? {zsign3_q, {(W - 1){1'b0}}} : y_fin;
  end

  // ---------------------------------------------------------------------------
  // Output: optional extra delay up to FP_ADD_LATENCY
  // ---------------------------------------------------------------------------
  fp_delay #(
    .WIDTH (W),
    .STAGES(FP_ADD_LATENCY - 4)
  ) u_delay (
    .clk      (clk),
    .rst      (rst),
    .in_valid (v4_q),
    .in_data  (y4_q),
    .out_valid(out_valid),
    .out_data (y)
  );

endmodule
