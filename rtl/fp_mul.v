// fp_mul: pipelined IEEE-754 multiplier, y = round(a * b), round to nearest
// even, gradual underflow, canonical quiet NaN out.
//
// Binary64 by default; EXP_W = 8, FRAC_W = 23 gives binary32 from the same code.
// One operation per clock: out_valid is in_valid delayed by exactly FP_MUL_LATENCY
// (fp_latency.vh) flip-flops and y is registered, so operands presented in
// cycle t are on y in cycle t + FP_MUL_LATENCY. The four pipeline registers are:
//
//   S1 unpack / partial products: operand classes, special-case result, exponent
//      sum, leading zeros of (subnormal) significands, and the significand product
//      as two partial products ma * mb[lo] and ma * mb[hi] (DSP-sized halves).
//   S2 product: sum of the partial products; normalisation shift chosen from the
//      input leading-zero counts (the product has lza+lzb or lza+lzb+1 leading
//      zeros), clamped so the exponent does not drop below the subnormal one;
//      mask of the product bits that will end up in the sticky bit.
//   S3 normalise: one barrel shift, left for normalisation or right for
//      subnormal results; sticky = OR of the masked product, beside the shift.
//   S4 round: last 1-bit normalisation, round to nearest even, pack, overflow to
//      infinity, special-case select. y is driven straight from this register.
//
// If fp_latency.vh asks for more than four cycles the extra cycles are plain
// delay registers on the output (retiming material); fewer than four is an
// elaboration error.
module fp_mul #(
  parameter integer EXP_W  = 11,
  parameter integer FRAC_W = 52
) (
  input  wire                  clk,
  input  wire                  rst,        // synchronous, active high: clears the valid pipeline
  input  wire                  in_valid,
  input  wire [EXP_W+FRAC_W:0] a,
  input  wire [EXP_W+FRAC_W:0] b,
  output wire                  out_valid,
  output wire [EXP_W+FRAC_W:0] y           // round(a * b)
);

  // fp_latency.vh declares the latencies of both units; this one uses only
  // FP_MUL_LATENCY, so the other is unused here by design.
  /* verilator lint_off UNUSEDPARAM */
  `include "fp_latency.vh"
  /* verilator lint_on UNUSEDPARAM */

  localparam integer W      = EXP_W + FRAC_W + 1;
  localparam integer MAN_W  = FRAC_W + 1;            // significand with hidden bit
  localparam integer PROD_W = 2 * MAN_W;
  localparam integer LO_W   = MAN_W / 2;             // b split for the partial products
  localparam integer HI_W   = MAN_W - LO_W;
  localparam integer LZ_W   = $clog2(MAN_W + 1);
  localparam integer SH_W   = $clog2(PROD_W + 1);    // shift amounts, 0..PROD_W
  localparam integer E_W    = EXP_W + 3;             // signed working exponent

  // Exponent constants, built by concatenation so they are exactly E_W wide.
  localparam [E_W-1:0] BIAS_M1 = {{(E_W - EXP_W + 1){1'b0}}, {(EXP_W - 2){1'b1}}, 1'b0};  // bias - 1
  localparam [E_W-1:0] E_ONE   = {{(E_W - 1){1'b0}}, 1'b1};
  localparam [E_W-1:0] E_TWO   = {{(E_W - 2){1'b0}}, 2'b10};
  localparam [E_W-1:0] E_PRODW = PROD_W[E_W-1:0];

  localparam [W-1:0] QNAN = {1'b0, {EXP_W{1'b1}}, 1'b1, {(FRAC_W - 1){1'b0}}};

  // ---------------------------------------------------------------------------
  // S1: unpack, classify, partial products
  // ---------------------------------------------------------------------------
  wire [EXP_W-1:0]  xa = a[W-2:FRAC_W];
  wire [EXP_W-1:0]  xb = b[W-2:FRAC_W];
  wire [FRAC_W-1:0] fa = a[FRAC_W-1:0];
  wire [FRAC_W-1:0] fb = b[FRAC_W-1:0];

  wire a_x0 = ~|xa, a_x1 = &xa, a_f0 = ~|fa;
  wire b_x0 = ~|xb, b_x1 = &xb, b_f0 = ~|fb;

  wire a_nan = a_x1 & ~a_f0, a_inf = a_x1 & a_f0, a_zero = a_x0 & a_f0;
  wire b_nan = b_x1 & ~b_f0, b_inf = b_x1 & b_f0, b_zero = b_x0 & b_f0;

  wire s_d = a[W-1] ^ b[W-1];

  // NaN in, 0 * inf; otherwise inf or zero dominates any finite operand.
  wire res_nan  = a_nan | b_nan | (a_inf & b_zero) | (a_zero & b_inf);
  wire res_inf  = a_inf | b_inf;
  wire special_d = a_nan | b_nan | a_inf | b_inf | a_zero | b_zero;
  wire [W-1:0] special_y_d = res_nan ? QNAN :
                             {s_d, {EXP_W{res_inf}}, {FRAC_W{1'b0}}};

  // Subnormals: hidden bit 0 and the exponent of the smallest normal.
  wire [MAN_W-1:0] ma = {~a_x0, fa};
  wire [MAN_W-1:0] mb = {~b_x0, fb};
  wire [EXP_W-1:0] ea = xa | {{(EXP_W - 1){1'b0}}, a_x0};
  wire [EXP_W-1:0] eb = xb | {{(EXP_W - 1){1'b0}}, b_x0};

  // Exponent of the result if the product's leading one is its MSB:
  // e0 = ea + eb - bias + 1.
  wire [E_W-1:0] e0_d = {3'b000, ea} + {3'b000, eb} - BIAS_M1;

  wire [LZ_W-1:0] lza, lzb;
  fp_lzc #(.WIDTH(MAN_W)) u_lzc_a (.in_i(ma), .cnt_o(lza));
  fp_lzc #(.WIDTH(MAN_W)) u_lzc_b (.in_i(mb), .cnt_o(lzb));

  wire [MAN_W+LO_W-1:0] pp_lo_d = ma * mb[LO_W-1:0];
  wire [MAN_W+HI_W-1:0] pp_hi_d = ma * mb[MAN_W-1:LO_W];

  reg                  v1_q;
  reg                  s1_q, special1_q;
  reg [W-1:0]          special_y1_q;
  reg [E_W-1:0]        e0_1_q;
  reg [LZ_W-1:0]       lza1_q, lzb1_q;
  reg [MAN_W+LO_W-1:0] pp_lo1_q;
  reg [MAN_W+HI_W-1:0] pp_hi1_q;

  always @(posedge clk) begin
    if (rst) v1_q <= 1'b0;
    else     v1_q <= in_valid;
  end

  // Data registers need no reset: they are only looked at together with valid.
  always @(posedge clk) begin
    s1_q         <= s_d;
    special1_q   <= special_d;
    special_y1_q <= special_y_d;
    e0_1_q       <= e0_d;
    lza1_q       <= lza;
    lzb1_q       <= lzb;
    pp_lo1_q     <= pp_lo_d;
    pp_hi1_q     <= pp_hi_d;
  end

  // ---------------------------------------------------------------------------
  // S2: product, shift decision
  // ---------------------------------------------------------------------------
  wire [PROD_W-1:0] prod_d = {{(PROD_W - MAN_W - LO_W){1'b0}}, pp_lo1_q} +
                             {pp_hi1_q, {LO_W{1'b0}}};

  // k = lza + lzb; the product then has k or k + 1 leading zeros.
  wire [SH_W-1:0] k    = {{(SH_W - LZ_W){1'b0}}, lza1_q} + {{(SH_W - LZ_W){1'b0}}, lzb1_q};
  wire [E_W-1:0]  ek   = e0_1_q - {{(E_W - SH_W){1'b0}}, k};
  // Only used when 0 <= e0 - 1 <= k, so the low bits suffice.
  wire [SH_W-1:0] e0m1 = e0_1_q[SH_W-1:0] - {{(SH_W - 1){1'b0}}, 1'b1};
  wire [E_W-1:0]  e1m0 = E_ONE - e0_1_q;

  // Full normalisation is safe while even the k + 1 case keeps exponent >= 1.
  wire full_norm = $signed(ek) >= $signed(E_TWO);
  // Otherwise the result exponent is pinned at 1: shift by e0 - 1, which is
  // <= k (never loses leading bits) or negative (right shift into the sticky).
  wire go_right  = ~full_norm & ($signed(e0_1_q) < $signed(E_ONE));
  wire [SH_W-1:0] lsh_d = full_norm ? k :
                          go_right  ? {SH_W{1'b0}} : e0m1;
  wire [SH_W-1:0] rsh_d = ~go_right ? {SH_W{1'b0}} :
                          ($signed(e1m0) > $signed(E_PRODW)) ? E_PRODW[SH_W-1:0] :
                          e1m0[SH_W-1:0];
  wire [E_W-1:0] er_hi_d = full_norm ? ek : E_ONE;

  // Product bits that S3 folds into the sticky bit (everything that lands below
  // the guard and its neighbour, plus what a right shift drops), as a mask
  // decoded here so the OR in S3 runs beside the shifter rather than after it.
  localparam [PROD_W-1:0] LOW_KEEP = {{(MAN_W + 2){1'b0}}, {(MAN_W - 2){1'b1}}};
  wire [PROD_W-1:0] st_mask_d = go_right ? ~(~LOW_KEEP << rsh_d) : (LOW_KEEP >> lsh_d);

  reg              v2_q;
  reg              s2_q, special2_q, full_norm2_q, go_right2_q;
  reg [W-1:0]      special_y2_q;
  reg [E_W-1:0]    er_hi2_q;
  reg [PROD_W-1:0] prod2_q;
  reg [SH_W-1:0]   lsh2_q, rsh2_q;
  reg [PROD_W-1:0] st_mask2_q;

  always @(posedge clk) begin
    if (rst) v2_q <= 1'b0;
    else     v2_q <= v1_q;
  end

  always @(posedge clk) begin
    s2_q         <= s1_q;
    special2_q   <= special1_q;
    special_y2_q <= special_y1_q;
    full_norm2_q <= full_norm;
    go_right2_q  <= go_right;
    er_hi2_q     <= er_hi_d;
    prod2_q      <= prod_d;
    lsh2_q       <= lsh_d;
    rsh2_q       <= rsh_d;
    st_mask2_q   <= st_mask_d;
  end

  // ---------------------------------------------------------------------------
  // S3: normalise
  // ---------------------------------------------------------------------------
  wire [PROD_W-1:0] shifted = go_right2_q ? (prod2_q >> rsh2_q) : (prod2_q << lsh2_q);

  // Keep the significand plus two bits (one for the final 1-bit normalisation,
  // one guard); everything below collapses into the sticky bit.
  wire [MAN_W+1:0] n_d  = shifted[PROD_W-1:MAN_W-2];
  wire             st_d = |(prod2_q & st_mask2_q);
  // The shifted-out low part is covered by the mask above (trimmed in synthesis).
  wire unused_shifted_low = |shifted[MAN_W-3:0];

  reg             v3_q;
  reg             s3_q, special3_q, full_norm3_q, st3_q;
  reg [W-1:0]     special_y3_q;
  reg [E_W-1:0]   er_hi3_q;
  reg [MAN_W+1:0] n3_q;

  always @(posedge clk) begin
    if (rst) v3_q <= 1'b0;
    else     v3_q <= v2_q;
  end

  always @(posedge clk) begin
    s3_q         <= s2_q;
    special3_q   <= special2_q;
    special_y3_q <= special_y2_q;
    full_norm3_q <= full_norm2_q;
    er_hi3_q     <= er_hi2_q;
    n3_q         <= n_d;
    st3_q        <= st_d;
  end

  // ---------------------------------------------------------------------------
  // S4: final normalisation, round, pack
  // ---------------------------------------------------------------------------
  // After a full normalisation the MSB may still be 0 (k + 1 leading zeros).
  wire             fine = full_norm3_q & ~n3_q[MAN_W+1];
  wire [MAN_W-1:0] m_r  = fine ? n3_q[MAN_W:1] : n3_q[MAN_W+1:2];
  wire             g_r  = fine ? n3_q[0] : n3_q[1];
  wire             st_r = st3_q | (~fine & n3_q[0]);
  wire [E_W-1:0]   er_r = fine ? er_hi3_q - E_ONE : er_hi3_q;

  wire [W-1:0] y_fin;
  fp_round #(
    .EXP_W (EXP_W),
    .FRAC_W(FRAC_W),
    .ER_W  (E_W)
  ) u_round (
    .sign_i(s3_q),
    .er_i  (er_r),
    .m_i   (m_r),
    .g_i   (g_r),
    .st_i  (st_r),
    .y_o   (y_fin)
  );

  reg         v4_q;
  reg [W-1:0] y4_q;

  always @(posedge clk) begin
    if (rst) v4_q <= 1'b0;
    else     v4_q <= v3_q;
  end

  always @(posedge clk) begin
    y4_q <= special3_q ? special_y3_q : y_fin;
  end

  // ---------------------------------------------------------------------------
  // Output: optional extra delay up to FP_MUL_LATENCY
  // ---------------------------------------------------------------------------
  fp_delay #(
    .WIDTH (W),
    .STAGES(FP_MUL_LATENCY - 4)
  ) u_delay (
    .clk      (clk),
    .rst      (rst),
    .in_valid (v4_q),
    .in_data  (y4_q),
    .out_valid(out_valid),
    .out_data (y)
  );

endmodule
