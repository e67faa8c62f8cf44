`default_nettype none
// fp_mul: pipelined IEEE-754 multiplier, y = round(a * b), round to nearest
// even, gradual underflow, canonical quiet NaN out.
//
// Binary64 by default; EXP_W = 8, FRAC_W = 23 gives binary32 from the same code.
// One operation per clock: out_valid is in_valid delayed by exactly FP_MUL_LATENCY
// (fp_latency.vh) flip-flops and y is registered, so operands presented in
// cycle t are on y in cycle t + FP_MUL_LATENCY. Ten pipeline registers:
//
//   S1 unpack: operand classes, special-case result, exponent sum; top half
//      of the leading-zero counts of both significands (hidden bit included:
//      0 for a normal operand).
//   S2 leading-zero counts: bottom half.
//   S3 normalise the significands (left shift by their leading zeros) and cut
//      them into three tiles of T bits each (T = 18 for binary64: the 18x18
//      multiplier tiles of the FPGA); result exponent for a product whose
//      leading one is its top bit. These are the multiplier input registers.
//   S4 tile products: nine products of at most T x (T-1) significant bits
//      (the multiplier output registers), so each fits one 18x18 unsigned
//      ECP5 MULT18X18D and one 25x18 signed DSP48E1; the four tiles whose
//      operands both have T significant bits leave the top bit of b's tile out
//      and register its correction words kx, ky beside them (README_fp.md,
//      "Multiplier tiles"); subnormal-result shift decoded from the exponent.
//   S5..S8 registered adder tree, two-input adds of at most 3T+3 bits: columns
//      of equal weight (the corrections ride in with the two tiles that are
//      not summed in S5), then the low and high halves, then the carry of the
//      low half into the high one. S8 holds the product's top MAN_W+2 bits (H)
//      and the OR of the bits below (sticky only).
//   S9 normalise: H or H << 1 (the product of two normalised significands has
//      its leading one at the top bit or one below), or a right shift into the
//      subnormal range; guard and sticky.
//   S10 round: round to nearest even, pack, overflow to infinity, special-case
//      select. y is driven straight from this register.
//
// No signal is wider than 64 bits, so Verilator evaluates native words.
//
// Enables: S1 loads only with in_valid; S2..S10 load together while any
// operation is in flight (busy_q), and all of them hold while the pipeline is
// empty. Every stage is a function of the stage before it only, and S1 holds
// the last valid operation, so a bubble behind an operation reloads the stages
// it passes with the values they already hold: the registers switch exactly as
// with one valid enable per stage, y keeps its last result while idle, but the
// simulation model (Verilator) has one data-dependent branch per cycle
// (in_valid) instead of ten (one per stage: at random input duty each is a
// coin flip for the host's branch predictor, which cost more than the skipped
// stages saved). The only
// difference: after a reset drops operations in flight, their remains may pass
// through y (with out_valid low) when the next operation enters.
//
// Only the valid bits and busy_q are reset. Data selects are ?: except the
// three whose condition is data (operand class, product's top bit), which the
// host compiler turned into mispredicted branches: the S9 exponent and the
// S10 special select are AND/OR, the normal operands' zero count comes from
// the hidden bit. (All selects as AND/OR masks cost ~460 LUT4 on ECP5 in
// 8bdfb5a.) If fp_latency.vh asks for more than ten
// cycles the extra cycles are delay registers on the output (fp_delay,
// retiming material); fewer is an elaboration error.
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

  localparam integer DEPTH  = 10;                     // pipeline registers below
  localparam integer W      = EXP_W + FRAC_W + 1;
  localparam integer MAN_W  = FRAC_W + 1;             // significand with hidden bit
  localparam integer T      = (MAN_W + 2) / 3;        // tile width
  localparam integer TW     = 3 * T;                  // tiled significand width
  localparam integer PAD    = TW - MAN_W;             // zeros below the significand
  localparam integer H_W    = MAN_W + 2;              // product top word: sig, guard, one more
  localparam integer KL     = H_W - TW;               // bits of H below weight 2^TW
  localparam integer X_W    = H_W + 1;
  localparam integer LZ_W   = $clog2(MAN_W + 1);
  localparam integer SH_W   = $clog2(X_W + 1);        // subnormal shift, 0..X_W
  localparam integer E_W    = EXP_W + 3;              // signed working exponent

  generate
    if (EXP_W < 3 || EXP_W > 11 || FRAC_W < 4 || FRAC_W > 52) begin : g_bad_format
      $error("fp_mul: EXP_W must be 3..11 and FRAC_W 4..52");
    end
    if (KL < 1) begin : g_bad_tiling
      $error("fp_mul: FRAC_W + 1 must not be 1 mod 3 (three equal tiles must leave a bit below the guard)");
    end
    if (FP_MUL_LATENCY < DEPTH) begin : g_bad_latency
      $error("fp_mul: FP_MUL_LATENCY must be at least 10 (the pipeline depth)");
    end
  endgenerate

  // Exponent constants, built by concatenation so they are exactly E_W wide.
  localparam [E_W-1:0] BIAS_M1 = {{(E_W - EXP_W + 1){1'b0}}, {(EXP_W - 2){1'b1}}, 1'b0};  // bias - 1
  localparam [E_W-1:0] E_TWO   = {{(E_W - 2){1'b0}}, 2'b10};
  localparam [E_W-1:0] E_XW    = X_W[E_W-1:0];

  // Valid pipeline: v_q[k] is high when stage S(k+1) holds an operation.
  reg [DEPTH-1:0] v_q;
  always @(posedge clk) begin
    if (rst) v_q <= {DEPTH{1'b0}};
    else     v_q <= {v_q[DEPTH-2:0], in_valid};
  end

  // busy_q = |v_q[DEPTH-2:0] (some stage S1..S9 holds an operation: S2..S10
  // load), registered from the inputs of those valid bits so that the enable
  // of ~1,700 flip-flops starts at a flip-flop.
  reg busy_q;
  always @(posedge clk) begin
    if (rst) busy_q <= 1'b0;
    else     busy_q <= in_valid | (|v_q[DEPTH-3:0]);
  end

  // Fields that ride along unchanged from S1 to S9: sign, special case
  // (NaN, infinity or zero result), NaN, infinity. S1's word loads with the
  // operands; S2..S9's are one flat shift vector (side_q[4k-1:4k-4] = stage
  // S(k+1)), a single 32-bit word per cycle in the Verilator model instead of
  // eight copies; the same 32 flip-flops.
  reg [3:0]  side1_q;
  reg [31:0] side_q;
  wire       sp8     = side_q[26];   // S8's special-case bit
  wire [3:0] side9_q = side_q[31:28];

  always @(posedge clk) begin
    if (busy_q) side_q <= {side_q[27:0], side1_q};
  end

  // ---------------------------------------------------------------------------
  // S1: unpack, classify, leading zeros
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
  wire res_nan   = a_nan | b_nan | (a_inf & b_zero) | (a_zero & b_inf);
  wire res_inf   = a_inf | b_inf;
  wire special_d = a_nan | b_nan | a_inf | b_inf | a_zero | b_zero;

  // Subnormals: hidden bit 0 and the exponent of the smallest normal.
  wire [MAN_W-1:0] ma = {~a_x0, fa};
  wire [MAN_W-1:0] mb = {~b_x0, fb};
  wire [EXP_W-1:0] ea = xa | {{(EXP_W - 1){1'b0}}, a_x0};
  wire [EXP_W-1:0] eb = xb | {{(EXP_W - 1){1'b0}}, b_x0};

  // Exponent of the result if the product's leading one is its top bit, for
  // normalised significands: e0 = ea + eb - bias + 1 (leading zeros come off in S3).
  wire [E_W-1:0] e0_d = {3'b000, ea} + {3'b000, eb} - BIAS_M1;

  // The counters hold a pipeline register (S1) after their top LZ_SPLIT levels;
  // their counts are complete in S2. Two levels in S1 (binary64: 32- and
  // 16-bit windows; three were S1's critical path at 6.6 ns on ECP5, behind
  // the unpack), the rest (down from a 16-bit window) in S2, which has no
  // other logic.
  localparam integer LZ_SPLIT = (LZ_W - 1) / 2;
  wire [LZ_W-1:0] lza_d, lzb_d;
  // They count the significand with its hidden bit, so a normal operand's
  // count is 0 by itself. (Before, they counted the fraction and S2 forced a
  // normal operand's count to 0: that select was a branch in the C++ model,
  // mispredicted whenever an operand was subnormal or zero.)
  fp_lzc #(.WIDTH(MAN_W), .SPLIT(LZ_SPLIT)) u_lzc_a (
    .clk(clk), .en_i(in_valid), .in_i(ma), .cnt_o(lza_d));
  fp_lzc #(.WIDTH(MAN_W), .SPLIT(LZ_SPLIT)) u_lzc_b (
    .clk(clk), .en_i(in_valid), .in_i(mb), .cnt_o(lzb_d));

  reg [MAN_W-1:0] ma1_q, mb1_q;
  reg [E_W-1:0]   e0_1_q;

  always @(posedge clk) begin
    if (in_valid) begin
      side1_q      <= {s_d, special_d, res_nan, res_inf};
      ma1_q          <= ma;
      mb1_q          <= mb;
      e0_1_q         <= e0_d;
    end
  end


  // ---------------------------------------------------------------------------
  // S2: leading-zero counts complete (0 for a normal operand)
  // ---------------------------------------------------------------------------
  reg [MAN_W-1:0] ma2_q, mb2_q;
  reg [LZ_W-1:0]  lza2_q, lzb2_q;
  reg [E_W-1:0]   e0_2_q;

  always @(posedge clk) begin
    if (busy_q) begin
      ma2_q  <= ma1_q;
      mb2_q  <= mb1_q;
      lza2_q <= lza_d;
      lzb2_q <= lzb_d;
      e0_2_q <= e0_1_q;
    end
  end

  // ---------------------------------------------------------------------------
  // S3: normalise the significands, cut into tiles (multiplier inputs)
  // ---------------------------------------------------------------------------
  wire [MAN_W-1:0] man = ma2_q << lza2_q;
  wire [MAN_W-1:0] mbn = mb2_q << lzb2_q;
  wire [TW:0]      ta  = {{(PAD + 1){1'b0}}, man} << PAD;
  wire [TW:0]      tb  = {{(PAD + 1){1'b0}}, mbn} << PAD;
  wire unused_tab = ta[TW] | tb[TW];
  wire [E_W-1:0]   etop_d = e0_2_q - {{(E_W - LZ_W){1'b0}}, lza2_q}
                                   - {{(E_W - LZ_W){1'b0}}, lzb2_q};

  reg [T-1:0]   a0_q, a1_q, a2_q, b0_q, b1_q, b2_q;
  reg [E_W-1:0] etop2_q;

  always @(posedge clk) begin
    if (busy_q) begin
      {a2_q, a1_q, a0_q} <= ta[TW-1:0];
      {b2_q, b1_q, b0_q} <= tb[TW-1:0];
      etop2_q            <= etop_d;
    end
  end

  // ---------------------------------------------------------------------------
  // S4: tile products; subnormal shift decision
  // ---------------------------------------------------------------------------
  // A result exponent below 1 (etop <= 1, see S9) means a right shift of
  // X = {H, 0} by 2 - etop, clamped at X_W (everything into the sticky bit).
  // etop <= 1 (signed): negative, 0 or 1. Then 2 - etop is positive and at
  // most bias + 2 MAN_W - 1 (etop >= 3 - bias - 2 MAN_W), so the clamp
  // compares unsigned; the shift is masked to 0 for a normal result. (Written with $signed compares and ?:,
  // the model spent ~20 host instructions on sign extensions here.)
  wire            sub_d  = etop2_q[E_W-1] | ~|etop2_q[E_W-2:1];
  wire [E_W-1:0]  rsh_e  = E_TWO - etop2_q;
  wire [SH_W-1:0] rsh_c  = (rsh_e >= E_XW) ? E_XW[SH_W-1:0] : rsh_e[SH_W-1:0];
  wire [SH_W-1:0] rsh_d  = rsh_c & {SH_W{sub_d}};

  // A DSP48E1 multiplies 25 x 18 signed, i.e. 24 x 17 unsigned: a product of
  // two T = 18 bit tiles would take two. Tiles 0 have T - PAD significant bits
  // (binary64: 17, the bottom pad bit is a constant 0), so every product with
  // a0 or b0 fits; for the four others b_j's top bit is left out,
  //   a_i * b_j = a_i * b_j[T-2:0] + (b_j[T-1] ? a_i : 0) * 2^(T-1),
  // and the corrections K_ij = b_j[T-1] ? a_i : 0 (weight 2^(T*(i+j)+T-1))
  // are registered as two words whose halves do not overlap:
  //   kx = {K12, K11} at 2^(3T-1), ky = {K22, K21} at 2^(4T-1).
  reg [2*T-1:0] p00_q, p01_q, p02_q, p10_q, p11_q, p12_q, p20_q, p21_q, p22_q;
  reg [2*T-1:0] kx_q, ky_q;
  wire [T-1:0]  k11_d = b1_q[T-1] ? a1_q : {T{1'b0}};
  wire [T-1:0]  k12_d = b2_q[T-1] ? a1_q : {T{1'b0}};
  wire [T-1:0]  k21_d = b1_q[T-1] ? a2_q : {T{1'b0}};
  wire [T-1:0]  k22_d = b2_q[T-1] ? a2_q : {T{1'b0}};
  // exponent, subnormal flag and shift, packed, S4..S8
  localparam integer EX_W = E_W + 1 + SH_W;
  reg [EX_W-1:0] ex4_q, ex5_q, ex6_q, ex7_q, ex8_q;

  always @(posedge clk) begin
    if (busy_q) begin
      p00_q   <= {{T{1'b0}}, a0_q} * {{T{1'b0}}, b0_q};
      p01_q   <= {{T{1'b0}}, a0_q} * {{T{1'b0}}, b1_q};
      p02_q   <= {{T{1'b0}}, a0_q} * {{T{1'b0}}, b2_q};
      p10_q   <= {{T{1'b0}}, a1_q} * {{T{1'b0}}, b0_q};
      p11_q   <= {{T{1'b0}}, a1_q} * {{(T + 1){1'b0}}, b1_q[T-2:0]};
      p12_q   <= {{T{1'b0}}, a1_q} * {{(T + 1){1'b0}}, b2_q[T-2:0]};
      p20_q   <= {{T{1'b0}}, a2_q} * {{T{1'b0}}, b0_q};
      p21_q   <= {{T{1'b0}}, a2_q} * {{(T + 1){1'b0}}, b1_q[T-2:0]};
      p22_q   <= {{T{1'b0}}, a2_q} * {{(T + 1){1'b0}}, b2_q[T-2:0]};
      kx_q    <= {k12_d, k11_d};
      ky_q    <= {k22_d, k21_d};
      ex4_q   <= {etop2_q, sub_d, rsh_d};
    end
  end

  // ---------------------------------------------------------------------------
  // S5: column sums, first level (product weight 2^(T*(i+j)) for p_ij); the
  //     tiles not summed here take the corrections: p11 + kx (column 2),
  //     and column 4 moves to weight 2^(4T-1) to take ky.
  // ---------------------------------------------------------------------------
  reg [2*T-1:0] c0_4_q;
  reg [3*T-1:0] p11_4_q;
  reg [2*T:0]   c1_4_q, c2a_4_q, c3_4_q, c4_4_q;

  always @(posedge clk) begin
    if (busy_q) begin
      c0_4_q   <= p00_q;
      c1_4_q   <= {1'b0, p01_q} + {1'b0, p10_q};
      c2a_4_q  <= {1'b0, p02_q} + {1'b0, p20_q};
      p11_4_q  <= {{T{1'b0}}, p11_q} + {1'b0, kx_q, {(T - 1){1'b0}}};
      c3_4_q   <= {1'b0, p12_q} + {1'b0, p21_q};
      c4_4_q   <= {p22_q, 1'b0} + {1'b0, ky_q};
      ex5_q    <= ex4_q;
    end
  end

  // ---------------------------------------------------------------------------
  // S6: middle column; low half (columns 0, 1), high half (columns 3, 4)
  // ---------------------------------------------------------------------------
  reg [3*T:0]   c2_5_q;
  reg [3*T+1:0] l1_5_q;
  reg [3*T:0]   h1_5_q;

  always @(posedge clk) begin
    if (busy_q) begin
      c2_5_q   <= {{T{1'b0}}, c2a_4_q} + {1'b0, p11_4_q};
      l1_5_q   <= {{(T + 2){1'b0}}, c0_4_q} + {1'b0, c1_4_q, {T{1'b0}}};
      h1_5_q   <= {{T{1'b0}}, c3_4_q} + {1'b0, c4_4_q, {(T - 1){1'b0}}};
      ex6_q    <= ex5_q;
    end
  end

  // ---------------------------------------------------------------------------
  // S7: split the middle column between the halves
  //     P = q_lo + hm * 2^TW, q_lo < 2^(TW+3)
  // ---------------------------------------------------------------------------
  reg [3*T+2:0] qlo6_q;
  reg [3*T+1:0] hm6_q;

  always @(posedge clk) begin
    if (busy_q) begin
      qlo6_q   <= {1'b0, l1_5_q} + {3'b000, c2_5_q[T-1:0], {(2 * T){1'b0}}};
      hm6_q    <= {1'b0, h1_5_q} + {{(T + 1){1'b0}}, c2_5_q[3*T:T]};
      ex7_q    <= ex6_q;
    end
  end

  // ---------------------------------------------------------------------------
  // S8: carry of the low half into the high one; top word H and sticky
  // ---------------------------------------------------------------------------
  // The product is below 2^(2*TW), so the top half fits TW bits.
  wire [3*T+1:0] pt_full = hm6_q + {{(3 * T - 1){1'b0}}, qlo6_q[3*T+2:3*T]};
  wire [TW-1:0]  pt      = pt_full[TW-1:0];
  wire [H_W-1:0] h_d     = {pt, qlo6_q[TW-1:TW-KL]};
  wire           stlo_d  = |qlo6_q[TW-KL-1:0];
  wire unused_pt_top = |pt_full[3*T+1:TW];

  // Sticky mask for S9, decoded here from the subnormal shift (known since S4)
  // so that S9's sticky is an AND-OR of H and a register: H bits below the
  // shift, which S9 shifts out or leaves as its lowest bit (0 for a normal
  // result: the shift is then 0).
  wire [SH_W-1:0] rsh_7  = ex7_q[SH_W-1:0];
  wire [X_W-1:0]  smask7 = ~({X_W{1'b1}} << rsh_7);
  wire unused_smask7 = smask7[X_W-1];

  reg [H_W-1:0] h7_q, stm7_q;
  reg           stlo7_q;

  always @(posedge clk) begin
    if (busy_q) begin
      h7_q     <= h_d;
      stm7_q   <= smask7[H_W-1:0];
      stlo7_q  <= stlo_d;
      ex8_q    <= ex7_q;
    end
  end

  // ---------------------------------------------------------------------------
  // S9: normalise / denormalise, guard and sticky
  // ---------------------------------------------------------------------------
  // X = {H, 0}. Normal result: the significand is H[top:2] if H's top bit is
  // set (exponent etop), else H[top-1:1] (exponent etop - 1): X >> 1 or X >> 0.
  // Result exponent below 1: right shift by 1 - (exponent) more, which is
  // X >> (2 - etop) in both cases, with exponent 1. etop = 1 with H's top bit set
  // is the normal case with exponent 1, and the same shift.
  wire [E_W-1:0]   etop7  = ex8_q[EX_W-1:SH_W+1];
  wire             sub7   = ex8_q[SH_W];
  wire [SH_W-1:0]  rsh7   = ex8_q[SH_W-1:0];
  wire             htop = h7_q[H_W-1];
  wire [X_W-1:0]   xw   = {h7_q, 1'b0};
  // (rsh7 is 0 for a normal result, see S4)
  wire [SH_W-1:0]  sh   = sub7 ? rsh7 : {{(SH_W - 1){1'b0}}, htop};
  wire [X_W-1:0]   xs   = xw >> sh;
  // Sticky: the bits below xs[1] are X's bits 0 .. sh, i.e. H's bits below sh:
  // H[0] for a normal result with htop set (sh = 1), the masked bits for a
  // subnormal one (sh = rsh7 >= 1, mask from S8), none otherwise. Not taken
  // from the shifter's output, so it is not in series with it.
  wire             st_d = stlo7_q | (htop & h7_q[0]) | |(h7_q & stm7_q);
  wire [MAN_W-1:0] m_d  = xs[H_W-1:2];
  wire             g_d  = xs[1];
  // er = etop - 1 + htop, or 1 for a subnormal result or a special case
  // (whose result S10 selects instead: er = 1 keeps fp_round's overflow
  // select from firing on it): a decrement by ~htop and an AND/OR. (Written
  // as ?:, the C++ compiler branched on htop, a coin flip per operation for
  // the host's branch predictor, and S10's overflow test on the special
  // cases' unused exponent.)
  wire             er1  = sub7 | sp8;
  wire [E_W-1:0]   er_n = etop7 - {{(E_W - 1){1'b0}}, ~htop};
  wire [E_W-1:0]   er_d = (er_n & {E_W{~er1}}) | {{(E_W - 1){1'b0}}, er1};
  wire unused_xs = xs[X_W-1] | xs[0];

  reg [MAN_W-1:0] m8_q;
  reg             g8_q, st8_q;
  reg [E_W-1:0]   er8_q;

  always @(posedge clk) begin
    if (busy_q) begin
      m8_q  <= m_d;
      g8_q  <= g_d;
      st8_q <= st_d;
      er8_q <= er_d;
    end
  end

  // ---------------------------------------------------------------------------
  // S10: round, pack
  // ---------------------------------------------------------------------------
  wire [W-1:0] y_fin;
  fp_round #(
    .EXP_W (EXP_W),
    .FRAC_W(FRAC_W),
    .ER_W  (E_W)
  ) u_round (
    .sign_i(side9_q[3]),
    .er_i  (er8_q),
    .m_i   (m8_q),
    .g_i   (g8_q),
    .st_i  (st8_q),
    .y_o   (y_fin)
  );

  // Special result: the canonical quiet NaN (sign 0, exponent ones, fraction
  // MSB), else infinity or zero with the product's sign.
  wire [3:0]   sd9       = side9_q;
  wire [W-1:0] special_y = {sd9[3] & ~sd9[1], {EXP_W{sd9[0] | sd9[1]}}, sd9[1],
                            {(FRAC_W - 1){1'b0}}};

  reg [W-1:0] y9_q;
  always @(posedge clk) begin
    // AND-OR select (a 2:1 multiplexer either way): as ?: the C++ compiler
    // made it a branch on the special case, mispredicted in ~30 % of cycles
    // with mixed operands
    if (busy_q) y9_q <= (y_fin & {W{~sd9[2]}}) | (special_y & {W{sd9[2]}});
  end

  // ---------------------------------------------------------------------------
  // Output: optional extra delay up to FP_MUL_LATENCY
  // ---------------------------------------------------------------------------
  fp_delay #(
    .WIDTH (W),
    .STAGES(FP_MUL_LATENCY - DEPTH)
  ) u_delay (
    .clk      (clk),
    .rst      (rst),
    .in_valid (v_q[9]),
    .in_data  (y9_q),
    .out_valid(out_valid),
    .out_data (y)
  );

endmodule
`default_nettype wire
