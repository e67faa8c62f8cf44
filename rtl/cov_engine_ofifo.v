// cov_engine_ofifo: result word FIFO and AXI4-Stream master of cov_engine.
//
// Write side: up to IN_WORDS 64-bit words per cycle with a mask; the masked
// words are packed, in index order, at consecutive FIFO positions. The writer
// must never overflow the FIFO (cov_engine reserves room before it starts a
// group of chains whose results land here).
//
// Read side: OUT_WORDS words per beat, first word in the low bits. A beat is
// offered when OUT_WORDS words are stored, or when the stored words are the
// last ones of the job (total_i words in all); that last beat may be partial,
// its unused words are zero and their tkeep bytes are 0, and it carries tlast.
// Once tvalid is high, tdata/tkeep/tlast hold until the handshake.
//
// The storage is modelled as a register array with IN_WORDS write ports and
// OUT_WORDS read ports; an FPGA build would bank it (IN_WORDS-way rotation).
module cov_engine_ofifo #(
  parameter integer IN_WORDS  = 36,
  parameter integer OUT_WORDS = 4,
  parameter integer DEPTH     = 512,    // words, power of two
  parameter integer CNT_W     = 32
) (
  input  wire                     clk,
  input  wire                     rst,        // synchronous, also used as flush

  input  wire [CNT_W-1:0]         total_i,    // words of the job
  input  wire                     wr_en_i,
  input  wire [IN_WORDS-1:0]      wr_mask_i,
  input  wire [IN_WORDS*64-1:0]   wr_data_i,

  output wire [OUT_WORDS*64-1:0]  m_axis_tdata,
  output wire [OUT_WORDS*8-1:0]   m_axis_tkeep,
  output wire                     m_axis_tvalid,
  input  wire                     m_axis_tready,
  output wire                     m_axis_tlast,

  output wire [CNT_W-1:0]         sent_o,     // words handed over so far
  output wire                     beat_o,     // a beat is handed over this cycle
  output wire [$clog2(OUT_WORDS+1)-1:0] beat_words_o
);

  localparam integer AW = $clog2(DEPTH);
  localparam integer OW = $clog2(OUT_WORDS + 1);

  reg [63:0]      mem [0:DEPTH-1];
  reg [AW-1:0]    wr_ptr_q, rd_ptr_q;
  reg [AW:0]      count_q;
  reg [CNT_W-1:0] sent_q;

  // write positions: prefix count of the mask
  reg [AW-1:0] pos [0:IN_WORDS-1];
  reg [AW:0]   wr_cnt;
  integer i;
  always @* begin
    wr_cnt = {(AW + 1){1'b0}};
    for (i = 0; i < IN_WORDS; i = i + 1) begin
      pos[i] = wr_ptr_q + wr_cnt[AW-1:0];
      wr_cnt = wr_cnt + {{AW{1'b0}}, wr_mask_i[i]};
    end
  end

  integer w;
  always @(posedge clk) begin
    if (wr_en_i) begin
      for (w = 0; w < IN_WORDS; w = w + 1) begin
        if (wr_mask_i[w]) mem[pos[w]] <= wr_data_i[w*64 +: 64];
      end
    end
  end

  // read side
  wire [CNT_W-1:0] remain   = total_i - sent_q;
  wire             last_bt  = ({{(CNT_W - AW - 1){1'b0}}, count_q} == remain) &&
                              (remain <= OUT_WORDS) && (count_q != 0);
  wire             full_bt  = (count_q >= OUT_WORDS[AW:0]);
  wire             valid    = full_bt || last_bt;
  wire [OW-1:0]    nwords   = last_bt ? remain[OW-1:0] : OUT_WORDS[OW-1:0];
  wire             fire     = valid && m_axis_tready;

  genvar o;
  generate
    for (o = 0; o < OUT_WORDS; o = o + 1) begin : g_out
      wire [AW-1:0] ra = rd_ptr_q + o[AW-1:0];
      wire          on = (o < nwords);
      assign m_axis_tdata[o*64 +: 64] = on ? mem[ra] : 64'd0;
      assign m_axis_tkeep[o*8 +: 8]   = {8{on}};
    end
  endgenerate

  assign m_axis_tvalid = valid;
  assign m_axis_tlast  = last_bt;
  assign sent_o        = sent_q;
  assign beat_o        = fire;
  assign beat_words_o  = nwords;

  always @(posedge clk) begin
    if (rst) begin
      wr_ptr_q <= {AW{1'b0}};
      rd_ptr_q <= {AW{1'b0}};
      count_q  <= {(AW + 1){1'b0}};
      sent_q   <= {CNT_W{1'b0}};
    end else begin
      if (wr_en_i) wr_ptr_q <= wr_ptr_q + wr_cnt[AW-1:0];
      if (fire) begin
        rd_ptr_q <= rd_ptr_q + {{(AW - OW){1'b0}}, nwords};
        sent_q   <= sent_q + {{(CNT_W - OW){1'b0}}, nwords};
      end
      count_q <= count_q + (wr_en_i ? wr_cnt : {(AW + 1){1'b0}})
                         - (fire ? {{(AW + 1 - OW){1'b0}}, nwords} : {(AW + 1){1'b0}});
    end
  end

endmodule
