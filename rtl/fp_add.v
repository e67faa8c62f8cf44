`default_nettype none
// fp_add: pipelined IEEE-754 adder, y = round(a + b), round to nearest even,
// gradual underflow, canonical quiet NaN out. Subtraction: flip b's sign bit.
//
// Binary64 by default; EXP_W = 8, FRAC_W = 23 gives binary32 from the same code.
// One operation per clock: out_valid is in_valid delayed by exactly FP_ADD_LATENCY
// (fp_latency.vh) flip-flops and y is registered, so operands presented in
// cycle t are on y in cycle t + FP_ADD_LATENCY. Six pipeline registers:
//
//   S1 compare/swap: order the operands by magnitude (one compare of the raw
//      encodings), special-case result, both exponent differences in parallel,
//      each clamped to the alignment range, then selected by the compare.
//   S2 align: right-shift the smaller significand into guard, round and sticky
//      bits; one-hot normalisation limit mask from the larger exponent.
//   S3 add + LZA: significand add or subtract (the result is never negative)
//      and, in parallel, the leading-zero anticipation vector.
//   S4 count: leading-zero count of the anticipation vector capped by the
//      limit mask (the exponent stops at the subnormal one); exact-zero flag.
//   S5 normalise: left shift by the count, 1-place correction (the
//      anticipation is exact or one short), exponent.
//   S6 round: round to nearest even, pack, overflow to infinity, exact-zero
//      sign, special-case select. y is driven straight from this register.
//
// Why guard/round/sticky are enough: if the exponents differ by 2 or more the
// difference needs at most a 1-bit left shift; if they differ by 0 or 1 no bit
// reaches the sticky position and the result is exact.
//
// No signal is wider than 64 bits for binary64 (Verilator native words). Data
// registers load only when their stage holds a valid operation; only the valid
// bits are reset. If fp_latency.vh asks for more than six cycles the extra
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

  localparam integer DEPTH = 6;
  localparam integer W     = EXP_W + FRAC_W + 1;
  localparam integer MAN_W = FRAC_W + 1;           // significand with hidden bit
  localparam integer ALN_W = MAN_W + 2;            // aligned small operand: + guard, round
  localparam integer SUM_W = MAN_W + 4;            // carry, significand, guard, round, sticky
  localparam integer ASH_W = $clog2(ALN_W + 1);    // alignment shift, 0..ALN_W
  localparam integer LZ_W  = $clog2(SUM_W + 1);
  localparam integer ER_W  = EXP_W + 2;

  generate
    if (EXP_W < 3 || EXP_W > 11 || FRAC_W < 4 || FRAC_W > 52) begin : g_bad_format
      $error("fp_add: EXP_W must be 3..11 and FRAC_W 4..52");
    end
    if (FP_ADD_LATENCY < DEPTH) begin : g_bad_latency
      $error("fp_add: FP_ADD_LATENCY must be at least 6 (the pipeline depth)");
    end
  endgenerate

  localparam [EXP_W-1:0] ALN_MAX = ALN_W[EXP_W-1:0];
  localparam [W-1:0]     QNAN    = {1'b0, {EXP_W{1'b1}}, 1'b1, {(FRAC_W - 1){1'b0}}};

  // Valid pipeline: v_q[k] is high when stage S(k+1) holds an operation.
  reg [DEPTH-1:0] v_q;
  always @(posedge clk) begin
    if (rst) v_q <= {DEPTH{1'b0}};
    else     v_q <= {v_q[DEPTH-2:0], in_valid};
  end

  // Fields that ride along unchanged from S1 to S5: sign of the larger operand,
  // sign of an exact zero, special case, NaN result, sign of an infinite result.
  localparam integer SIDE = DEPTH - 1;
  reg [SIDE-1:0] s_q, zsign_q, special_q, nan_q, isign_q;

  genvar k;
  generate
    for (k = 1; k < SIDE; k = k + 1) begin : g_side
      always @(posedge clk) begin
        if (v_q[k-1]) begin
          s_q[k]       <= s_q[k-1];
          zsign_q[k]   <= zsign_q[k-1];
          special_q[k] <= special_q[k-1];
          nan_q[k]     <= nan_q[k-1];
          isign_q[k]   <= isign_q[k-1];
        end
      end
    end
  endgenerate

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
  wire [ASH_W-1:0] sh_ab = (d_ab > ALN_MAX) ? ALN_MAX[ASH_W-1:0] : d_ab[ASH_W-1:0];
  wire [ASH_W-1:0] sh_ba = (d_ba > ALN_MAX) ? ALN_MAX[ASH_W-1:0] : d_ba[ASH_W-1:0];

  reg             sub1_q;
  reg [EXP_W-1:0] e1_q;
  reg [MAN_W-1:0] m_big1_q, m_small1_q;
  reg [ASH_W-1:0] ash1_q;

  always @(posedge clk) begin
    if (in_valid) begin
      s_q[0]       <= swap ? sb : sa;
      zsign_q[0]   <= zsign_d;
      special_q[0] <= special_d;
      nan_q[0]     <= res_nan;
      isign_q[0]   <= inf_sign;
      sub1_q       <= sa ^ sb;
      e1_q         <= swap ? eb : ea;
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
  wire [SUM_W-1:0] limit_d = LIMIT_TOP >> e1_q;

  reg             sub2_q;
  reg [EXP_W-1:0] e2_q;
  reg [MAN_W-1:0] m_big2_q;
  reg [ALN_W:0]   small_al2_q;
  reg [SUM_W-1:0] limit2_q;

  always @(posedge clk) begin
    if (v_q[0]) begin
      sub2_q      <= sub1_q;
      e2_q        <= e1_q;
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
  wire [SUM_W-1:0] sum_d      = sub2_q ? big_ext - small_ext2 : big_ext + small_ext2;

  // For big - small (never negative) the highest set bit of
  //   f[i] = (a[i] ^ b[i]) & ~(~a[i-1] & b[i-1])
  // sits at the difference's leading one or one place above it (the first
  // differing bit, extended down a run of borrow bits a=0/b=1). An effective add
  // needs at most one place of normalisation (carry or not), so its predictor
  // is a constant top bit. The 1-place error is fixed after the shift in S5.
  wire [SUM_W-1:0] lza_x  = big_ext ^ small_ext2;
  wire [SUM_W-2:0] lza_bw = ~big_ext[SUM_W-2:0] & small_ext2[SUM_W-2:0];
  wire [SUM_W-1:0] lza_f  = sub2_q ? (lza_x & ~{lza_bw, 1'b0}) :
                                     {1'b1, {(SUM_W - 1){1'b0}}};

  reg [EXP_W-1:0] e3_q;
  reg [SUM_W-1:0] sum3_q, lzin3_q;

  always @(posedge clk) begin
    if (v_q[1]) begin
      e3_q    <= e2_q;
      sum3_q  <= sum_d;
      lzin3_q <= lza_f | limit2_q;
    end
  end

  // ---------------------------------------------------------------------------
  // S4: leading-zero count, exact zero
  // ---------------------------------------------------------------------------
  wire [LZ_W-1:0] lz_d;
  fp_lzc #(.WIDTH(SUM_W)) u_lzc (.in_i(lzin3_q), .cnt_o(lz_d));

  reg [EXP_W-1:0] e4_q;
  reg [SUM_W-1:0] sum4_q;
  reg [LZ_W-1:0]  lz4_q;
  reg             zero4_q;

  always @(posedge clk) begin
    if (v_q[2]) begin
      e4_q    <= e3_q;
      sum4_q  <= sum3_q;
      lz4_q   <= lz_d;
      zero4_q <= ~|sum3_q;
    end
  end

  // ---------------------------------------------------------------------------
  // S5: normalise
  // ---------------------------------------------------------------------------
  // Shift by the anticipated count, then one more place if the MSB is still 0,
  // unless the count already reached the subnormal limit (count == e).
  wire [SUM_W-1:0] norm_p = sum4_q << lz4_q;
  wire             fine   = ~norm_p[SUM_W-1] & ({{(EXP_W - LZ_W){1'b0}}, lz4_q} < e4_q);
  wire [SUM_W-1:0] norm   = fine ? {norm_p[SUM_W-2:0], 1'b0} : norm_p;
  wire [ER_W-1:0]  er_p   = {2'b00, e4_q} + {{(ER_W - 1){1'b0}}, 1'b1} -
                            {{(ER_W - LZ_W){1'b0}}, lz4_q};
  wire [ER_W-1:0]  er_d   = fine ? er_p - {{(ER_W - 1){1'b0}}, 1'b1} : er_p;

  reg             zero5_q, g5_q, st5_q;
  reg [ER_W-1:0]  er5_q;
  reg [MAN_W-1:0] m5_q;

  always @(posedge clk) begin
    if (v_q[3]) begin
      zero5_q <= zero4_q;
      er5_q   <= er_d;
      m5_q    <= norm[SUM_W-1:4];
      g5_q    <= norm[3];
      st5_q   <= |norm[2:0];
    end
  end

  // ---------------------------------------------------------------------------
  // S6: round, pack
  // ---------------------------------------------------------------------------
  wire [W-1:0] y_fin;
  fp_round #(
    .EXP_W (EXP_W),
    .FRAC_W(FRAC_W),
    .ER_W  (ER_W)
  ) u_round (
    .sign_i(s_q[4]),
    .er_i  (er5_q),
    .m_i   (m5_q),
    .g_i   (g5_q),
    .st_i  (st5_q),
    .y_o   (y_fin)
  );

  wire [W-1:0] special_y = nan_q[4] ? QNAN : {isign_q[4], {EXP_W{1'b1}}, {FRAC_W{1'b0}}};

  reg [W-1:0] y6_q;
  always @(posedge clk) begin
    if (v_q[4]) y6_q <= special_q[4] ? special_y :
                        zero5_q      ? {zsign_q[4], {(W - 1){1'b0}}} : y_fin;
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
    .in_valid (v_q[5]),
    .in_data  (y6_q),
    .out_valid(out_valid),
    .out_data (y)
  );

endmodule
`default_nettype wire
