// Formal wrapper of rtl/cov_engine_obuf.v (result tile buffer and serialiser). One job
// between resets, as in the engine (the buffer is flushed at every job start). The
// writer follows the engine's rules: it never writes a full buffer (slots written and
// not yet read, counted from wr_i and rd_o), never an empty tile, nothing after the
// job's last tile; the chunk side's ready is free. Checked at the ports:
//   a_hold   while ch_valid && !ch_ready, valid / n / last / data hold
//   a_n      1 <= ch_n <= W
//   a_count  no underflow: words out <= words in, a slot is read only when one is filled
//   a_data   the words leave in stream order with their values (tracked word anywhere)
//   a_last   last exactly on the chunk that carries the job's final word, nothing after
module fv_obuf #(
  parameter integer LANES = 6,
  parameter integer W     = 2,
  parameter integer DEPTH = 4,
  parameter integer CW    = $clog2(W + 1)
) (
  input wire                clk,
  input wire                rst,
  input wire                wr_i,
  input wire [LANES-1:0]    wr_mask_i,
  input wire                wr_last_i,
  input wire [LANES*64-1:0] wr_data_i,
  input wire                ch_ready_i
);
  wire            rd, ch_valid, ch_last;
  wire [CW-1:0]   ch_n;
  wire [W*64-1:0] ch_data;

  cov_engine_obuf #(.LANES(LANES), .OUT_WORDS(W), .DEPTH(DEPTH)) dut (
    .clk (clk), .rst (rst),
    .wr_i (wr_i), .wr_mask_i (wr_mask_i), .wr_last_i (wr_last_i), .wr_data_i (wr_data_i),
    .rd_o (rd),
    .ch_valid_o (ch_valid), .ch_n_o (ch_n), .ch_last_o (ch_last), .ch_data_o (ch_data),
    .ch_ready_i (ch_ready_i)
  );

  reg f_past = 1'b0;
  always @(posedge clk) f_past <= 1'b1;
  initial assume (rst);

  wire ch_fire = ch_valid && ch_ready_i;

  // slots filled and not yet read; words written / sent; the job's end
  reg [7:0] used, in_pos, out_pos;
  reg       last_in, done;
  reg [7:0] cnt;                         // words of this write (popcount of the mask)
  integer l;
  always @* begin
    cnt = 8'd0;
    for (l = 0; l < LANES; l = l + 1) cnt = cnt + {7'd0, wr_mask_i[l]};
  end

  always @(posedge clk) begin
    if (!rst) begin
      if (wr_i) assume ((used < DEPTH) && (wr_mask_i != {LANES{1'b0}}) && !last_in);
    end
  end

  // tracked word: stream position idx, captured when written, checked when sent
  (* anyconst *) reg [7:0] idx;
  reg        got;
  reg [63:0] val;
  reg [7:0]  pos;
  integer k;
  always @(posedge clk) begin
    if (rst) begin
      used    <= 8'd0;
      in_pos  <= 8'd0;
      out_pos <= 8'd0;
      last_in <= 1'b0;
      done    <= 1'b0;
      got     <= 1'b0;
    end else begin
      used <= used + {7'd0, wr_i} - {7'd0, rd};
      if (wr_i) in_pos <= in_pos + cnt;
      if (ch_fire) out_pos <= out_pos + {{(8 - CW){1'b0}}, ch_n};
      if (wr_i && wr_last_i) last_in <= 1'b1;
      if (ch_fire && ch_last) done <= 1'b1;
      if (wr_i) begin
        pos = in_pos;
        for (k = 0; k < LANES; k = k + 1) begin
          if (wr_mask_i[k]) begin
            if (pos == idx) begin
              got <= 1'b1;
              val <= wr_data_i[k*64 +: 64];
            end
            pos = pos + 8'd1;
          end
        end
      end
    end
  end

  integer m;
  reg data_ok;
  always @* begin
    data_ok = 1'b1;
    for (m = 0; m < W; m = m + 1) begin
      if ((m < ch_n) && (out_pos + m == idx) && (!got || (ch_data[m*64 +: 64] != val)))
        data_ok = 1'b0;
    end
  end

  always @(posedge clk) begin
    if (f_past && !$past(rst) && !rst && $past(ch_valid && !ch_ready_i)) begin
      a_hold: assert (ch_valid && (ch_n == $past(ch_n)) && (ch_last == $past(ch_last)) &&
                      (ch_data == $past(ch_data)));
    end
    if (f_past && !rst) begin
      if (rd) a_count_rd: assert (used != 8'd0);
      a_count: assert ((out_pos <= in_pos) && (used <= DEPTH));
      if (ch_valid) begin
        a_n: assert ((ch_n >= 1) && (ch_n <= W));
        a_count_n: assert (out_pos + ch_n <= in_pos);
        a_data: assert (data_ok);
        a_last: assert (ch_last == (last_in && (out_pos + ch_n == in_pos)));
      end
      if (done) a_after: assert (!ch_valid);
    end
  end
endmodule
