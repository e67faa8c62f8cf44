// Formal wrapper of rtl/cov_engine_opack.v (the output gearbox: chunks of 1..W
// result words in, dense W-word beats with tkeep / tlast out). One job between
// resets, as in the engine (the gearbox is flushed at every job start). The input
// follows the stream rules of the serialiser in front of it (valid held until
// ready, payload stable); the beat side's ready is free. Checked at the ports:
//   a_hold   while beat_valid && !beat_ready, valid / data / keep / n / last hold
//   a_keep   keep = the first n words' bytes, 1 <= n <= W, the words after n are 0
//   a_full   every beat but the job's last carries W words (dense packing)
//   a_count  no underflow (out <= in) and no overflow (held <= 3W-1 words)
//   a_data   the words leave in order with their values (tracked word at any position)
//   a_last   last exactly on the beat that carries the job's final word, nothing after
module fv_opack #(
  parameter integer W  = 2,
  parameter integer CW = $clog2(W + 1)
) (
  input wire            clk,
  input wire            rst,
  input wire            in_valid_i,
  input wire [CW-1:0]   in_n_i,
  input wire            in_last_i,
  input wire [W*64-1:0] in_data_i,
  input wire            beat_ready_i
);
  wire            in_ready, beat_valid, beat_last;
  wire [W*64-1:0] beat_data;
  wire [W*8-1:0]  beat_keep;
  wire [CW-1:0]   beat_n;

  cov_engine_opack #(.OUT_WORDS(W)) dut (
    .clk (clk), .rst (rst),
    .in_valid_i (in_valid_i), .in_n_i (in_n_i), .in_last_i (in_last_i),
    .in_data_i (in_data_i), .in_ready_o (in_ready),
    .beat_valid_o (beat_valid), .beat_ready_i (beat_ready_i), .beat_data_o (beat_data),
    .beat_keep_o (beat_keep), .beat_n_o (beat_n), .beat_last_o (beat_last)
  );

  localparam integer B  = 3 * W - 1;     // the gearbox's documented capacity

  reg f_past = 1'b0;
  always @(posedge clk) f_past <= 1'b1;
  initial assume (rst);

  wire push = in_valid_i && in_ready;
  wire pop  = beat_valid && beat_ready_i;

  reg fin;    // the job's last chunk was taken
  reg done;   // the job's last beat was taken
  always @(posedge clk) begin
    if (rst) begin
      fin  <= 1'b0;
      done <= 1'b0;
    end else begin
      if (push && in_last_i) fin <= 1'b1;
      if (pop && beat_last) done <= 1'b1;
    end
  end

  // input rules
  always @(posedge clk) begin
    if (!rst) begin
      if (in_valid_i) assume ((in_n_i >= 1) && (in_n_i <= W) && !fin);
      if (f_past && !$past(rst) && $past(in_valid_i && !in_ready))
        assume (in_valid_i && (in_n_i == $past(in_n_i)) && (in_last_i == $past(in_last_i)) &&
                (in_data_i == $past(in_data_i)));
    end
  end

  // words taken (in_pos) and sent (out_pos); one word, at a free stream position
  // idx, is followed through the gearbox with its value (the tracked-word scoreboard)
  reg  [7:0]  in_pos, out_pos;
  wire [7:0]  held = in_pos - out_pos;
  (* anyconst *) reg [7:0] idx;
  reg         got;
  reg  [63:0] val;
  integer i;
  always @(posedge clk) begin
    if (rst) begin
      in_pos  <= 8'd0;
      out_pos <= 8'd0;
      got     <= 1'b0;
    end else begin
      if (push) in_pos <= in_pos + {{(8 - CW){1'b0}}, in_n_i};
      if (pop) out_pos <= out_pos + {{(8 - CW){1'b0}}, beat_n};
      for (i = 0; i < W; i = i + 1) begin
        if (push && (i < in_n_i) && (in_pos + i == idx)) begin
          got <= 1'b1;
          val <= in_data_i[i*64 +: 64];
        end
      end
    end
  end

  integer k;
  reg keep_ok, data_ok;
  always @* begin
    keep_ok = 1'b1;
    data_ok = 1'b1;
    for (k = 0; k < W; k = k + 1) begin
      if ((beat_keep[k*8 +: 8] != {8{k < beat_n}}) ||
          ((k >= beat_n) && (beat_data[k*64 +: 64] != 64'd0))) keep_ok = 1'b0;
      if ((k < beat_n) && (out_pos + k == idx) && (!got || (beat_data[k*64 +: 64] != val)))
        data_ok = 1'b0;
    end
  end
  always @(posedge clk) begin
    if (f_past && !$past(rst) && !rst && $past(beat_valid && !beat_ready_i)) begin
      a_hold: assert (beat_valid && (beat_data == $past(beat_data)) &&
                      (beat_keep == $past(beat_keep)) && (beat_n == $past(beat_n)) &&
                      (beat_last == $past(beat_last)));
    end
    if (f_past && !rst) begin
      a_count: assert (held <= B);
      if (beat_valid) begin
        a_count_n: assert (beat_n <= held);
        a_keep: assert (keep_ok);
        a_data: assert (data_ok);
        a_keep_n: assert ((beat_n >= 1) && (beat_n <= W));
        if (!beat_last) a_full: assert (beat_n == W);
        a_last: assert (beat_last == (fin && (held == {{(8 - CW){1'b0}}, beat_n})));
      end
      if (done) a_after: assert (!beat_valid && (held == 8'd0));
      // words a full beat needs, or the job's end, always make a beat (no word stuck)
      if ((held >= W) || (fin && (held != 8'd0))) a_offer: assert (beat_valid);
    end
  end
endmodule
