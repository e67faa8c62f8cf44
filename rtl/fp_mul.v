`default_nettype none
// fp_mul: pipelined IEEE-754 multiplier, y = round(a * b), round to nearest
// even, gradual underflow, canonical quiet NaN out.
//
// Binary64 by default; EXP_W = 8, FRAC_W = 23 gives binary32 from the same code.
// One operation per clock: out_valid is in_valid delayed by exactly FP_MUL_LATENCY
// (fp_latency.vh) flip-flops and y is registered, so operands presented in
// cycle t are on y in cycle t + FP_MUL_LATENCY. Nine pipeline registers:
//
//   S1 unpack: operand classes, special-case result, exponent sum, leading
//      zeros of both significands (subnormal inputs).
//   S2 normalise the significands (left shift by their leading zeros) and cut
//      them into three tiles of T bits each (T = 18 for binary64: the 18x18
//      multiplier tiles of the FPGA); result exponent for a product whose
//      leading one is its top bit. These are the multiplier input registers.
//   S3 tile products: nine T x T products (the multiplier output registers);
//      subnormal-result shift and sticky mask decoded from the exponent.
//   S4..S7 registered adder tree, two-input adds of at most 3T+3 bits: columns
//      of equal weight, then the low and high halves, then the carry of the low
//      half into the high one. S7 holds the product's top MAN_W+2 bits (H) and
//      the OR of the bits below (sticky only).
//   S8 normalise: H or H << 1 (the product of two normalised significands has
//      its leading one at the top bit or one below), or a right shift into the
//      subnormal range; guard and sticky.
//   S9 round: round to nearest even, pack, overflow to infinity, special-case
//      select. y is driven straight from this register.
//
// No signal is wider than 64 bits, so Verilator evaluates native words. Data
// registers load only when their stage holds a valid operation (valid-gated
// enables); only the valid bits are reset. If fp_latency.vh asks for more than
// nine cycles the extra cycles are delay registers on the output (fp_delay,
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

  localparam integer DEPTH  = 9;                      // pipeline registers below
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
      $error("fp_mul: FP_MUL_LATENCY must be at least 9 (the pipeline depth)");
    end
  endgenerate

  // Exponent constants, built by concatenation so they are exactly E_W wide.
  localparam [E_W-1:0] BIAS_M1 = {{(E_W - EXP_W + 1){1'b0}}, {(EXP_W - 2){1'b1}}, 1'b0};  // bias - 1
  localparam [E_W-1:0] E_ONE   = {{(E_W - 1){1'b0}}, 1'b1};
  localparam [E_W-1:0] E_TWO   = {{(E_W - 2){1'b0}}, 2'b10};
  localparam [E_W-1:0] E_XW    = X_W[E_W-1:0];

  localparam [W-1:0] QNAN = {1'b0, {EXP_W{1'b1}}, 1'b1, {(FRAC_W - 1){1'b0}}};

  // Valid pipeline: v_q[k] is high when stage S(k+1) holds an operation.
  reg [DEPTH-1:0] v_q;
  always @(posedge clk) begin
    if (rst) v_q <= {DEPTH{1'b0}};
    else     v_q <= {v_q[DEPTH-2:0], in_valid};
  end

  // Fields that ride along unchanged from S1 to S8: sign, special case
  // (NaN, infinity or zero result), NaN, infinity.
  localparam integer SIDE = DEPTH - 1;
  reg [SIDE-1:0] s_q, special_q, nan_q, inf_q;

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
  // normalised significands: e0 = ea + eb - bias + 1 (leading zeros come off in S2).
  wire [E_W-1:0] e0_d = {3'b000, ea} + {3'b000, eb} - BIAS_M1;

  wire [LZ_W-1:0] lza_d, lzb_d;
  fp_lzc #(.WIDTH(MAN_W)) u_lzc_a (.in_i(ma), .cnt_o(lza_d));
  fp_lzc #(.WIDTH(MAN_W)) u_lzc_b (.in_i(mb), .cnt_o(lzb_d));

  reg [MAN_W-1:0] ma1_q, mb1_q;
  reg [LZ_W-1:0]  lza1_q, lzb1_q;
  reg [E_W-1:0]   e0_1_q;

  always @(posedge clk) begin
    if (in_valid) begin
      s_q[0]         <= s_d;
      special_q[0]   <= special_d;
      nan_q[0]       <= res_nan;
      inf_q[0]       <= res_inf;
      ma1_q          <= ma;
      mb1_q          <= mb;
      lza1_q         <= lza_d;
      lzb1_q         <= lzb_d;
      e0_1_q         <= e0_d;
    end
  end

  // The side fields move one stage per valid operation.
  genvar k;
  generate
    for (k = 1; k < SIDE; k = k + 1) begin : g_side
      always @(posedge clk) begin
        if (v_q[k-1]) begin
          s_q[k]       <= s_q[k-1];
          special_q[k] <= special_q[k-1];
          nan_q[k]     <= nan_q[k-1];
          inf_q[k]     <= inf_q[k-1];
        end
      end
    end
  endgenerate

  // ---------------------------------------------------------------------------
  // S2: normalise the significands, cut into tiles (multiplier inputs)
  // ---------------------------------------------------------------------------
  wire [MAN_W-1:0] man = ma1_q << lza1_q;
  wire [MAN_W-1:0] mbn = mb1_q << lzb1_q;
  wire [TW:0]      ta  = {{(PAD + 1){1'b0}}, man} << PAD;
  wire [TW:0]      tb  = {{(PAD + 1){1'b0}}, mbn} << PAD;
  wire unused_tab = ta[TW] | tb[TW];
  wire [E_W-1:0]   etop_d = e0_1_q - {{(E_W - LZ_W){1'b0}}, lza1_q}
                                   - {{(E_W - LZ_W){1'b0}}, lzb1_q};

  reg [T-1:0]   a0_q, a1_q, a2_q, b0_q, b1_q, b2_q;
  reg [E_W-1:0] etop2_q;

  always @(posedge clk) begin
    if (v_q[0]) begin
      {a2_q, a1_q, a0_q} <= ta[TW-1:0];
      {b2_q, b1_q, b0_q} <= tb[TW-1:0];
      etop2_q            <= etop_d;
    end
  end

  // ---------------------------------------------------------------------------
  // S3: tile products; subnormal shift decision
  // ---------------------------------------------------------------------------
  // A result exponent below 1 (etop <= 1, see S8) means a right shift of
  // X = {H, 0} by 2 - etop, clamped at X_W (everything into the sticky bit).
  wire            sub_d  = $signed(etop2_q) <= $signed(E_ONE);
  wire [E_W-1:0]  rsh_e  = E_TWO - etop2_q;
  wire [SH_W-1:0] rsh_d  = ~sub_d ? {SH_W{1'b0}} :
                           ($signed(rsh_e) >= $signed(E_XW)) ? E_XW[SH_W-1:0] :
                           rsh_e[SH_W-1:0];

  reg [2*T-1:0] p00_q, p01_q, p02_q, p10_q, p11_q, p12_q, p20_q, p21_q, p22_q;
  reg [E_W-1:0] etop3_q;
  reg           sub3_q;
  reg [SH_W-1:0] rsh3_q;

  always @(posedge clk) begin
    if (v_q[1]) begin
      p00_q   <= {{T{1'b0}}, a0_q} * {{T{1'b0}}, b0_q};
      p01_q   <= {{T{1'b0}}, a0_q} * {{T{1'b0}}, b1_q};
      p02_q   <= {{T{1'b0}}, a0_q} * {{T{1'b0}}, b2_q};
      p10_q   <= {{T{1'b0}}, a1_q} * {{T{1'b0}}, b0_q};
      p11_q   <= {{T{1'b0}}, a1_q} * {{T{1'b0}}, b1_q};
      p12_q   <= {{T{1'b0}}, a1_q} * {{T{1'b0}}, b2_q};
      p20_q   <= {{T{1'b0}}, a2_q} * {{T{1'b0}}, b0_q};
      p21_q   <= {{T{1'b0}}, a2_q} * {{T{1'b0}}, b1_q};
      p22_q   <= {{T{1'b0}}, a2_q} * {{T{1'b0}}, b2_q};
      etop3_q <= etop2_q;
      sub3_q  <= sub_d;
      rsh3_q  <= rsh_d;
    end
  end

  // ---------------------------------------------------------------------------
  // S4: column sums, first level (product weight 2^(T*(i+j)) for p_ij)
  // ---------------------------------------------------------------------------
  reg [2*T-1:0] c0_4_q, p11_4_q, c4_4_q;
  reg [2*T:0]   c1_4_q, c2a_4_q, c3_4_q;
  reg [E_W-1:0] etop4_q;
  reg           sub4_q;
  reg [X_W-1:0] smask4_q;

  always @(posedge clk) begin
    if (v_q[2]) begin
      c0_4_q   <= p00_q;
      c1_4_q   <= {1'b0, p01_q} + {1'b0, p10_q};
      c2a_4_q  <= {1'b0, p02_q} + {1'b0, p20_q};
      p11_4_q  <= p11_q;
      c3_4_q   <= {1'b0, p12_q} + {1'b0, p21_q};
      c4_4_q   <= p22_q;
      etop4_q  <= etop3_q;
      sub4_q   <= sub3_q;
      // bits of X that a subnormal right shift drops into the sticky bit
      smask4_q <= ~({X_W{1'b1}} << rsh3_q);
    end
  end

  // ---------------------------------------------------------------------------
  // S5: middle column; low half (columns 0, 1), high half (columns 3, 4)
  // ---------------------------------------------------------------------------
  reg [2*T+1:0] c2_5_q;
  reg [3*T+1:0] l1_5_q;
  reg [3*T:0]   h1_5_q;
  reg [E_W-1:0] etop5_q;
  reg           sub5_q;
  reg [X_W-1:0] smask5_q;

  always @(posedge clk) begin
    if (v_q[3]) begin
      c2_5_q   <= {1'b0, c2a_4_q} + {2'b00, p11_4_q};
      l1_5_q   <= {{(T + 2){1'b0}}, c0_4_q} + {1'b0, c1_4_q, {T{1'b0}}};
      h1_5_q   <= {{T{1'b0}}, c3_4_q} + {1'b0, c4_4_q, {T{1'b0}}};
      etop5_q  <= etop4_q;
      sub5_q   <= sub4_q;
      smask5_q <= smask4_q;
    end
  end

  // ---------------------------------------------------------------------------
  // S6: split the middle column between the halves
  //     P = q_lo + hm * 2^TW, q_lo < 2^(TW+3)
  // ---------------------------------------------------------------------------
  reg [3*T+2:0] qlo6_q;
  reg [3*T+1:0] hm6_q;
  reg [E_W-1:0] etop6_q;
  reg           sub6_q;
  reg [X_W-1:0] smask6_q;

  always @(posedge clk) begin
    if (v_q[4]) begin
      qlo6_q   <= {1'b0, l1_5_q} + {3'b000, c2_5_q[T-1:0], {(2 * T){1'b0}}};
      hm6_q    <= {1'b0, h1_5_q} + {{(2 * T){1'b0}}, c2_5_q[2*T+1:T]};
      etop6_q  <= etop5_q;
      sub6_q   <= sub5_q;
      smask6_q <= smask5_q;
    end
  end

  // ---------------------------------------------------------------------------
  // S7: carry of the low half into the high one; top word H and sticky
  // ---------------------------------------------------------------------------
  // The product is below 2^(2*TW), so the top half fits TW bits.
  wire [3*T+1:0] pt_full = hm6_q + {{(3 * T - 1){1'b0}}, qlo6_q[3*T+2:3*T]};
  wire [TW-1:0]  pt      = pt_full[TW-1:0];
  wire [H_W-1:0] h_d     = {pt, qlo6_q[TW-1:TW-KL]};
  wire           stlo_d  = |qlo6_q[TW-KL-1:0];
  wire unused_pt_top = |pt_full[3*T+1:TW];

  reg [H_W-1:0] h7_q;
  reg           stlo7_q;
  reg [E_W-1:0] etop7_q;
  reg           sub7_q;
  reg [X_W-1:0] smask7_q;
  reg [SH_W-1:0] rsh4_q, rsh5_q, rsh6_q, rsh7_q;

  always @(posedge clk) begin
    if (v_q[2]) rsh4_q <= rsh3_q;
    if (v_q[3]) rsh5_q <= rsh4_q;
    if (v_q[4]) rsh6_q <= rsh5_q;
    if (v_q[5]) begin
      h7_q     <= h_d;
      stlo7_q  <= stlo_d;
      etop7_q  <= etop6_q;
      sub7_q   <= sub6_q;
      smask7_q <= smask6_q;
      rsh7_q   <= rsh6_q;
    end
  end

  // ---------------------------------------------------------------------------
  // S8: normalise / denormalise, guard and sticky
  // ---------------------------------------------------------------------------
  // X = {H, 0}. Normal result: the significand is H[top:2] if H's top bit is
  // set (exponent etop), else H[top-1:1] (exponent etop - 1): X >> 1 or X >> 0.
  // Result exponent below 1: right shift by 1 - (exponent) more, which is
  // X >> (2 - etop) in both cases, with exponent 1. etop = 1 with H's top bit set
  // is the normal case with exponent 1, and the same shift.
  wire             htop = h7_q[H_W-1];
  wire [X_W-1:0]   xw   = {h7_q, 1'b0};
  wire [SH_W-1:0]  sh   = sub7_q ? rsh7_q : {{(SH_W - 1){1'b0}}, htop};
  wire [X_W-1:0]   xs   = xw >> sh;
  wire             lost = sub7_q & |(xw & smask7_q);
  wire [MAN_W-1:0] m_d  = xs[H_W-1:2];
  wire             g_d  = xs[1];
  wire             st_d = xs[0] | lost | stlo7_q;
  wire [E_W-1:0]   er_d = sub7_q ? E_ONE : (htop ? etop7_q : etop7_q - E_ONE);
  wire unused_xs_top = xs[X_W-1];

  reg [MAN_W-1:0] m8_q;
  reg             g8_q, st8_q;
  reg [E_W-1:0]   er8_q;

  always @(posedge clk) begin
    if (v_q[6]) begin
      m8_q  <= m_d;
      g8_q  <= g_d;
      st8_q <= st_d;
      er8_q <= er_d;
    end
  end

  // ---------------------------------------------------------------------------
  // S9: round, pack
  // ---------------------------------------------------------------------------
  wire [W-1:0] y_fin;
  fp_round #(
    .EXP_W (EXP_W),
    .FRAC_W(FRAC_W),
    .ER_W  (E_W)
  ) u_round (
    .sign_i(s_q[7]),
    .er_i  (er8_q),
    .m_i   (m8_q),
    .g_i   (g8_q),
    .st_i  (st8_q),
    .y_o   (y_fin)
  );

  wire [W-1:0] special_y = nan_q[7] ? QNAN : {s_q[7], {EXP_W{inf_q[7]}}, {FRAC_W{1'b0}}};

  reg [W-1:0] y9_q;
  always @(posedge clk) begin
    if (v_q[7]) y9_q <= special_q[7] ? special_y : y_fin;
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
    .in_valid (v_q[8]),
    .in_data  (y9_q),
    .out_valid(out_valid),
    .out_data (y)
  );

endmodule
`default_nettype wire
