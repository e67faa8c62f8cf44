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

  reg [B*64-1:0] buf_q;     // word i in bits [64i +: 64]
  reg [BCW-1:0] cnt_q;      // words held
  reg           fin_q;      // the job's last chunk has been taken

  localparam [BCW-1:0] W_B  = W[BCW-1:0];
  localparam integer   W2   = 2 * W;
  localparam [BCW-1:0] W2_B = W2[BCW-1:0];

  // cnt_q / fin_q decodes, registered with them (from their next values), so the
  // handshakes and the 64-bit word selects start at flip-flops:
  //   full_q  cnt >= W                 (a full beat is held)
  //   last_q  fin && 0 < cnt <= W      (the job's last, partial or full, beat)
  //   rdy_q   cnt < 2W && !fin         (in_ready_o)
  //   oh_q    one-hot cnt
  reg           full_q, last_q, rdy_q;
  reg [B:0]     oh_q;
  wire          full_bt = full_q;
  wire          last_bt = last_q;
  wire          bvalid  = full_bt || last_bt;
  wire [BCW-1:0] nw     = full_bt ? W_B : cnt_q;
  wire          pop     = bvalid && beat_ready_i;
  wire          push    = in_valid_i && in_ready_o;
  wire [BCW-1:0] base   = pop ? (cnt_q - nw) : cnt_q;   // first free word after the beat

  assign in_ready_o   = rdy_q;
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

  // Chunk word m goes to slot base + m. base is cnt_q (no beat taken), cnt_q - W (a
  // full beat taken) or 0 (the last, partial beat taken), so slot i takes word m
  // when cnt_q is i - m, i + W - m, or when i == m: one bit of the one-hot count
  // (ohx: oh_q with W zeros below and 2W above, so every index is in range). At
  // most one word goes to a slot (an AND-OR select).
  wire pop_full = pop && full_bt;
  wire pop_part = pop && !full_bt;
  wire [6*W-1:0] ohx = {{(2 * W){1'b0}}, oh_q, {W{1'b0}}};
  // The buffer's next value, a function called where the buffer loads: without a
  // chunk or a beat nothing moves, so the selects are evaluated (in Verilator) and
  // toggle (on silicon) only in the cycles that push or pop.
  function [B*64-1:0] next_buf;
    input [B*64-1:0] cur;
    input [W*64-1:0] din;
    input [CW-1:0]   n;
    input            do_push, do_pop, p_full, p_part;
    input [6*W-1:0]  oh;
    integer i, m;
    reg [63:0] nxt, win;
    reg        hit, take;
    begin
      for (i = 0; i < B; i = i + 1) begin
        take = 1'b0;
        win  = 64'd0;
        for (m = 0; m < W; m = m + 1) begin
          hit = p_part ? (m == i) : p_full ? oh[i - m + 2 * W] : oh[i - m + W];
          if (do_push && (m < n) && hit) begin
            take = 1'b1;
            win  = win | din[m*64 +: 64];
          end
        end
        nxt = cur[i*64 +: 64];
        if (do_pop) nxt = (i + W < B) ? cur[((i + W) % B)*64 +: 64] : 64'd0;
        next_buf[i*64 +: 64] = take ? win : nxt;
      end
    end
  endfunction
  always @(posedge clk) begin
    if (push || pop)
      buf_q <= next_buf(buf_q, in_data_i, in_n_i, push, pop, pop_full, pop_part, ohx);
  end

  // (without a push or a pop the count and its decodes keep their values)
  wire [BCW-1:0] cnt_d = base + (push ? {{(BCW - CW){1'b0}}, in_n_i} : {BCW{1'b0}});
  wire           fin_d = (push && in_last_i) || (fin_q && !(pop && last_bt));
  integer j;
  always @(posedge clk) begin
    if (rst) begin
      cnt_q  <= {BCW{1'b0}};
      fin_q  <= 1'b0;
      full_q <= 1'b0;
      last_q <= 1'b0;
      rdy_q  <= 1'b1;
      oh_q   <= {{B{1'b0}}, 1'b1};
    end else if (push || pop) begin
      cnt_q  <= cnt_d;
      fin_q  <= fin_d;
      full_q <= (cnt_d >= W_B);
      last_q <= fin_d && (cnt_d != {BCW{1'b0}}) && (cnt_d <= W_B);
      rdy_q  <= (cnt_d < W2_B) && !fin_d;
      for (j = 0; j <= B; j = j + 1) oh_q[j] <= (cnt_d == j[BCW-1:0]);
    end
  end

endmodule
`default_nettype wire
