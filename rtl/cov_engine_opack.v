`default_nettype none
// cov_engine_opack: output gearbox of cov_engine. Takes chunks of 1 .. OUT_WORDS
// consecutive result words (word 0 in the low bits) and packs them densely
// into beats of OUT_WORDS words. A beat is offered when OUT_WORDS words are
// held, or when the held words end the job (the chunk flagged in_last_i has
// been taken): that last beat may be partial, its unused words are zero and
// their keep bits are 0, and it carries beat_last_o.
//
// Buffer: 3*OUT_WORDS-1 word registers. in_ready_o depends on registers only
// (fewer than 2*OUT_WORDS words held), so one chunk a cycle flows through
// while the beat side is ready. A beat shifts the buffer by OUT_WORDS words.
module cov_engine_opack #(
  parameter integer OUT_WORDS = 4,
  parameter integer CW        = $clog2(OUT_WORDS + 1)   // chunk word count width
) (
  input  wire                    clk,
  input  wire                    rst,          // synchronous, also the job-start flush

  input  wire                    in_valid_i,
  input  wire [CW-1:0]           in_n_i,       // words in the chunk, 1 .. OUT_WORDS
  input  wire                    in_last_i,    // the chunk ends the job
  input  wire [OUT_WORDS*64-1:0] in_data_i,
  output wire                    in_ready_o,

  output wire                    beat_valid_o,
  input  wire                    beat_ready_i,
  output wire [OUT_WORDS*64-1:0] beat_data_o,
  output wire [OUT_WORDS*8-1:0]  beat_keep_o,
  output wire [CW-1:0]           beat_n_o,     // words in the beat
  output wire                    beat_last_o
);

  localparam integer W   = OUT_WORDS;
  localparam integer B   = 3 * W - 1;           // buffer words
  localparam integer BCW = $clog2(B + 1);

  generate
    if ((W != 1) && (W != 2) && (W != 4) && (W != 8)) begin : g_bad
      $error("cov_engine_opack: OUT_WORDS must be 1, 2, 4 or 8");
    end
  endgenerate

  wire [B*64-1:0] buf_q;    // word i in bits [64i +: 64] (the registers of g_word)
  reg [BCW-1:0] cnt_q;      // words held
  reg           fin_q;      // the job's last chunk has been taken

  localparam [BCW-1:0] W_B  = W[BCW-1:0];
  localparam integer   W2   = 2 * W;
  localparam [BCW-1:0] W2_B = W2[BCW-1:0];

  wire          full_bt = (cnt_q >= W_B);
  wire          last_bt = fin_q && (cnt_q != {BCW{1'b0}}) && (cnt_q <= W_B);
  wire          bvalid  = full_bt || last_bt;
  wire [BCW-1:0] nw     = full_bt ? W_B : cnt_q;
  wire          pop     = bvalid && beat_ready_i;
  wire          push    = in_valid_i && in_ready_o;
  wire [BCW-1:0] base   = pop ? (cnt_q - nw) : cnt_q;   // first free word after the beat

  assign in_ready_o   = (cnt_q < W2_B) && !fin_q;
  assign beat_valid_o = bvalid;
  assign beat_last_o  = last_bt;
  assign beat_n_o     = nw[CW-1:0];

  genvar o;
  generate
    for (o = 0; o < W; o = o + 1) begin : g_beat
      wire on = (o < nw);
      assign beat_data_o[o*64 +: 64] = on ? buf_q[o*64 +: 64] : 64'd0;
      assign beat_keep_o[o*8 +: 8]   = {8{on}};
    end
  endgenerate

  // Word register i: after a beat it takes word i + W (zero past the end); a chunk
  // pushed at position base fills words base .. base + in_n_i - 1 (word i takes
  // chunk word i - base). Its enable is a beat or a chunk word landing on it, so the
  // registers hold (no evaluation in Verilator, no switching on silicon) in the
  // cycles nothing moves.
  function [63:0] word_in;
    input [OUT_WORDS*64-1:0] data;
    input [BCW-1:0]          rel;      // i - base
    integer m;
    begin
      word_in = 64'd0;
      for (m = 0; m < W; m = m + 1) begin
        if (rel == m[BCW-1:0]) word_in = data[m*64 +: 64];
      end
    end
  endfunction

  genvar i;
  generate
    for (i = 0; i < B; i = i + 1) begin : g_word
      localparam [BCW-1:0] I_B = i;
      reg  [63:0]    w_q;
      wire [BCW-1:0] rel  = I_B - base;          // chunk word landing here (if base <= i)
      wire           fill = push && (base <= I_B) && (rel < {{(BCW - CW){1'b0}}, in_n_i});
      wire [63:0]    shifted;
      if (i + W < B) begin : g_sh
        assign shifted = buf_q[(i + W)*64 +: 64];
      end else begin : g_end
        assign shifted = 64'd0;
      end
      always @(posedge clk) begin
        if (fill)     w_q <= word_in(in_data_i, rel);
        else if (pop) w_q <= shifted;
      end
      assign buf_q[i*64 +: 64] = w_q;
    end
  endgenerate

  always @(posedge clk) begin
    if (rst) begin
      cnt_q <= {BCW{1'b0}};
      fin_q <= 1'b0;
    end else begin
      cnt_q <= base + (push ? {{(BCW - CW){1'b0}}, in_n_i} : {BCW{1'b0}});
      if (push && in_last_i) fin_q <= 1'b1;
      else if (pop && last_bt) fin_q <= 1'b0;
    end
  end

endmodule
`default_nettype wire
