`default_nettype none
// fp_lzc: leading-zero counter, combinational, 2 <= WIDTH <= 62.
//
// cnt_o is the number of zeros above the most significant set bit of in_i,
// WIDTH when in_i is all zeros. The input is placed at the top of a P-bit word
// (P = next power of two above WIDTH) with a single terminating 1 right below
// it, so the all-zero case needs no special handling.
//
// Halving search: count bit k says "the upper half of the current 2^(k+1)-bit
// window is zero"; the window then moves to the lower half. Every step is one
// zero-detect and one 2:1 word select on a word of at most 64 bits, so the
// simulator evaluates about six native-word operations; the hardware is the
// usual mux-tree LZC (each count bit selects between the zero flags of aligned
// groups of the input), log2(P) select levels deep. One source for both.
module fp_lzc #(
  parameter integer WIDTH = 57  // 2 .. 62
) (
  input  wire [WIDTH-1:0]              in_i,
  output wire [$clog2(WIDTH + 1)-1:0] cnt_o
);

  localparam integer LEVELS = $clog2(WIDTH + 1);
  localparam integer P      = 1 << LEVELS;  // padded width, P >= WIDTH + 1

  generate
    if (WIDTH < 2 || WIDTH > 62) begin : g_bad_width
      $error("fp_lzc: WIDTH must be 2 .. 62 (padded word of at most 64 bits)");
    end
  endgenerate

  // in_i at the top, a terminating 1 right below it, zeros after that.
  wire [P-1:0] padded = {in_i, 1'b1, {(P - WIDTH - 1){1'b0}}};

  // win[k] is the 2^(k+1)-bit window still searched before count bit k is decided.
  genvar k;
  generate
    for (k = LEVELS - 1; k >= 0; k = k - 1) begin : g_step
      localparam integer HALF = 1 << k;
      wire [2*HALF-1:0] win;
      wire              upper_zero = ~|win[2*HALF-1:HALF];
      if (k == LEVELS - 1) begin : g_top
        assign win = padded;
      end else begin : g_next
        assign win = g_step[k+1].upper_zero ? g_step[k+1].win[2*HALF-1:0] :
                                              g_step[k+1].win[4*HALF-1:2*HALF];
      end
      assign cnt_o[k] = upper_zero;
    end
  endgenerate

  // The last window's lower bit is never looked at.
  wire unused_last = g_step[0].win[0];

endmodule
`default_nettype wire
