`default_nettype none
// fp_lzc: leading-zero counter, 2 <= WIDTH <= 62, optionally split by a
// pipeline register.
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
// usual mux-tree LZC, one zero-detect and select level per count bit. One
// source for both.
//
// SPLIT = 0: combinational (clk, en_i unused). SPLIT = s > 0: the top s count
// bits and the remaining window are registered (loaded when en_i is high), the
// other levels follow the register: cnt_o is valid one cycle after in_i.
module fp_lzc #(
  parameter integer WIDTH = 57,
  parameter integer SPLIT = 0
) (
  input  wire                          clk,
  input  wire                          en_i,
  input  wire [WIDTH-1:0]              in_i,
  output wire [$clog2(WIDTH + 1)-1:0] cnt_o
);

  localparam integer LEVELS = $clog2(WIDTH + 1);
  localparam integer P      = 1 << LEVELS;  // padded width, P >= WIDTH + 1
  localparam integer KB     = LEVELS - SPLIT;  // first level after the register

  generate
    if (WIDTH < 2 || WIDTH > 62) begin : g_bad_width
      $error("fp_lzc: WIDTH must be 2 .. 62 (padded word of at most 64 bits)");
    end
    if (SPLIT < 0 || SPLIT >= LEVELS) begin : g_bad_split
      $error("fp_lzc: SPLIT must be 0 .. $clog2(WIDTH + 1) - 1");
    end
  endgenerate

  // in_i at the top, a terminating 1 right below it, zeros after that.
  wire [P-1:0] padded = {in_i, 1'b1, {(P - WIDTH - 1){1'b0}}};

  // g_step[k].win is the 2^(k+1)-bit window searched for count bit k.
  genvar k;
  generate
    for (k = LEVELS - 1; k >= 0; k = k - 1) begin : g_step
      localparam integer HALF = 1 << k;
      wire [2*HALF-1:0] win;
      wire              upper_zero = ~|win[2*HALF-1:HALF];
      if (k == LEVELS - 1) begin : g_top
        assign win = padded;
      end else begin : g_next
        wire [2*HALF-1:0] sel = g_step[k+1].upper_zero ? g_step[k+1].win[2*HALF-1:0] :
                                                         g_step[k+1].win[4*HALF-1:2*HALF];
        if (SPLIT > 0 && k == KB - 1) begin : g_reg
          reg [2*HALF-1:0] win_q;
          always @(posedge clk) begin
            if (en_i) win_q <= sel;
          end
          assign win = win_q;
        end else begin : g_comb
          assign win = sel;
        end
      end
    end
  endgenerate

  generate
    if (SPLIT > 0) begin : g_cnt_reg
      // The top count bits, gathered into one word and registered with one
      // assignment (bit-by-bit assignments would be read-modify-writes of the
      // register in the Verilator model).
      wire [SPLIT-1:0] hi_d;
      reg  [SPLIT-1:0] hi_q;
      genvar j;
      for (j = 0; j < SPLIT; j = j + 1) begin : g_hi
        assign hi_d[j] = g_step[KB+j].upper_zero;
      end
      always @(posedge clk) begin
        if (en_i) hi_q <= hi_d;
      end
      for (j = 0; j < KB; j = j + 1) begin : g_lo
        assign cnt_o[j] = g_step[j].upper_zero;
      end
      assign cnt_o[LEVELS-1:KB] = hi_q;
    end else begin : g_cnt_comb
      genvar j;
      for (j = 0; j < LEVELS; j = j + 1) begin : g_all
        assign cnt_o[j] = g_step[j].upper_zero;
      end
      wire unused_clk_en = clk ^ en_i;
    end
  endgenerate

  // The last window's lower bit is never looked at.
  wire unused_last = g_step[0].win[0];

endmodule
`default_nettype wire
