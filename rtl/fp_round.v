`default_nettype none
// fp_round: round-to-nearest-even and pack, combinational (last stage of
// fp_mul and fp_add).
//
// The finite value to round is m * 2^(er - BIAS - FRAC_W) plus a tail that is
// described by the guard bit g (weight 1/2 ulp) and the sticky bit st (any
// weight below). The caller guarantees er >= 1 and that m is normalised
// (m[FRAC_W] = 1) unless er == 1, in which case m may be subnormal.
//
// Packing trick: the encoding {er - 1, 0} + m puts the hidden bit into the
// exponent LSB, so a subnormal (hidden bit 0) gets exponent field 0, and the
// rounding increment carries naturally from subnormal to normal and from the
// largest finite number to infinity.
module fp_round #(
  parameter integer EXP_W  = 11,
  parameter integer FRAC_W = 52,
  parameter integer ER_W   = EXP_W + 3  // width of er, unsigned, >= EXP_W + 1
) (
  input  wire                  sign_i,
  input  wire [ER_W-1:0]       er_i,
  input  wire [FRAC_W:0]       m_i,
  input  wire                  g_i,
  input  wire                  st_i,
  output wire [EXP_W+FRAC_W:0] y_o
);

  // er - 1 >= 2^EXP_W - 2 means the exponent before rounding is already the
  // all-ones (infinity) code or above.
  generate
    if (EXP_W < 3 || FRAC_W < 2 || ER_W < EXP_W + 1) begin : g_bad_param
      $error("fp_round: needs EXP_W >= 3, FRAC_W >= 2, ER_W >= EXP_W + 1");
    end
  endgenerate

  localparam [ER_W-1:0] OVF_M1 = {{(ER_W - EXP_W){1'b0}}, {(EXP_W - 1){1'b1}}, 1'b0};

  wire [ER_W-1:0] er_m1 = er_i - {{(ER_W - 1){1'b0}}, 1'b1};
  wire            ovf   = er_m1 >= OVF_M1;
  wire            rup   = g_i & (st_i | m_i[0]);

  // Without ovf, er - 1 <= 2^EXP_W - 3 and the sum fits EXP_W + FRAC_W bits;
  // a carry into the all-ones exponent leaves a zero fraction, i.e. infinity.
  wire [EXP_W+FRAC_W-1:0] mag = {er_m1[EXP_W-1:0], {FRAC_W{1'b0}}} +
                                {{(EXP_W - 1){1'b0}}, m_i} +
                                {{(EXP_W + FRAC_W - 1){1'b0}}, rup};

  assign y_o = ovf ? {sign_i, {EXP_W{1'b1}}, {FRAC_W{1'b0}}} : {sign_i, mag};

endmodule
`default_nettype wire
