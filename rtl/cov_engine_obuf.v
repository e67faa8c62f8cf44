`default_nettype none
// cov_engine_obuf: result tile buffer and serialiser of cov_engine.
//
// Write side: one tile a cycle at most (wr_i): LANES result words, one per
// lane, of which the lanes in wr_mask_i are results (in lane index order they
// are the tile's words of the output stream). Every lane has its own 64-bit
// wide, DEPTH-deep RAM bank (one write port, registered read with enable); all
// banks are written at the same slot. A descriptor RAM of the same depth keeps
// per slot the mask, each lane's position among the tile's words (its prefix
// count, computed on write), the index of its last chunk and that chunk's word
// count.
//
// Read side: the banks' read registers hold the tile being serialised; it is
// sent as chunks of up to OUT_WORDS consecutive words (word m of chunk c is the
// lane whose position is c*OUT_WORDS + m, an AND-OR select over the lanes)
// into an output register stage. The next tile is read in the cycle the last
// chunk of a multi-chunk tile is taken (chunks flow without a bubble), or the
// cycle after a one-chunk tile (the read enable depends on registers only).
// rd_o pulses when a slot is read (it is free again).
// The writer must not overrun the buffer (cov_engine reserves slots).
module cov_engine_obuf #(
  parameter integer LANES     = 36,
  parameter integer OUT_WORDS = 4,
  parameter integer DEPTH     = 16,                     // tiles, power of two
  parameter integer CW        = $clog2(OUT_WORDS + 1)
) (
  input  wire                    clk,
  input  wire                    rst,          // synchronous, also the job-start flush

  input  wire                    wr_i,
  input  wire [LANES-1:0]        wr_mask_i,
  input  wire                    wr_last_i,    // the job's last tile
  input  wire [LANES*64-1:0]     wr_data_i,

  output wire                    rd_o,         // a slot was read (freed)

  output wire                    ch_valid_o,
  output wire [CW-1:0]           ch_n_o,
  output wire                    ch_last_o,
  output wire [OUT_WORDS*64-1:0] ch_data_o,
  input  wire                    ch_ready_i
);

  localparam integer W   = OUT_WORDS;
  localparam integer AW  = $clog2(DEPTH);
  localparam integer PW  = $clog2(LANES + 1);           // position / count width
  localparam integer LW  = $clog2(W);                   // word-in-chunk bits
  localparam integer NCH = (LANES + W - 1) / W;         // chunks of a full tile
  localparam integer XW  = (NCH > 1) ? $clog2(NCH) : 1; // chunk index width
  localparam integer BS  = (LANES % 6 == 0) ? 6 : LANES; // prefix block size
  localparam integer NB  = LANES / BS;
  localparam integer DSW = 1 + XW + CW + LANES * PW + LANES; // descriptor width

  generate
    if ((DEPTH < 2) || ((1 << AW) != DEPTH)) begin : g_bad_depth
      $error("cov_engine_obuf: DEPTH must be a power of two >= 2");
    end
    if (LANES < 1) begin : g_bad_lanes
      $error("cov_engine_obuf: LANES must be at least 1");
    end
  endgenerate

  // ---------------------------------------------------------------------------
  // write side: prefix count of the mask (blocks of BS lanes, then block
  // offsets), and the tile's chunking: last chunk index and its word count
  // (computed here so the read side compares indices only)
  // ---------------------------------------------------------------------------
  reg [LANES*PW-1:0] wpos;
  reg [PW-1:0]       wcnt;
  reg [PW-1:0]       blk_base, loc;
  integer b, l;
  always @* begin
    blk_base = {PW{1'b0}};
    wpos     = {(LANES * PW){1'b0}};
    for (b = 0; b < NB; b = b + 1) begin
      loc = {PW{1'b0}};
      for (l = 0; l < BS; l = l + 1) begin
        wpos[(b*BS + l)*PW +: PW] = blk_base + loc;
        loc = loc + {{(PW - 1){1'b0}}, wr_mask_i[b*BS + l]};
      end
      blk_base = blk_base + loc;
    end
    wcnt = blk_base;
  end
  // a written tile holds at least one word: wcnt - 1 splits into the last
  // chunk's index (high bits) and its word count - 1 (low LW bits)
  /* verilator lint_off UNUSEDSIGNAL */
  wire [PW+XW+CW-1:0] wcm1 = {{(XW + CW){1'b0}}, wcnt - {{(PW - 1){1'b0}}, 1'b1}};
  /* verilator lint_on UNUSEDSIGNAL */
  wire [XW-1:0] w_lc = wcm1[LW +: XW];
  wire [CW-1:0] w_ln;
  generate
    if (LW == 0) begin : g_ln1
      assign w_ln = {{(CW - 1){1'b0}}, 1'b1};
    end else begin : g_lnw
      wire [CW-1:0] lo = {{(CW - LW){1'b0}}, wcm1[LW-1:0]};
      assign w_ln = lo + {{(CW - 1){1'b0}}, 1'b1};
    end
  endgenerate

  reg [AW:0] wr_ptr_q, rd_ptr_q;
  wire       avail = (wr_ptr_q != rd_ptr_q);

  // ---------------------------------------------------------------------------
  // read side control
  // ---------------------------------------------------------------------------
  // The slot read (re) depends on registers only, not on the descriptor that
  // comes out of the RAM: a tile is read when the read registers are free, or
  // in the cycle its predecessor's last chunk goes if that chunk is known to be
  // the last one a cycle ahead (pre_q: any chunk after the first). A one-chunk
  // tile therefore costs two cycles, a c-chunk tile c.
  reg           cv_q;        // the read registers hold a tile
  reg [XW-1:0]  cidx_q;      // its next chunk
  reg           pre_q;       // that chunk is the tile's last (known a cycle ahead)
  wire [DSW-1:0] desc;
  wire          d_last = desc[DSW-1];
  wire [XW-1:0] d_lc   = desc[DSW-2 -: XW];
  wire [CW-1:0] d_ln   = desc[DSW-2-XW -: CW];
  wire [LANES*PW-1:0] d_pos = desc[LANES +: LANES * PW];
  wire [LANES-1:0]    d_msk = desc[0 +: LANES];

  wire        tail    = (cidx_q == d_lc);
  wire        o_ready;                         // the output register takes a chunk
  wire        ch_fire = cv_q && o_ready;
  wire        done    = ch_fire && tail;
  wire        re      = avail && (!cv_q || (ch_fire && pre_q));

  assign rd_o = re;
  wire [CW-1:0] c_n    = tail ? d_ln : W[CW-1:0];
  wire          c_last = d_last && tail;
  wire [XW-1:0] cidx_inc = cidx_q + {{(XW - 1){1'b0}}, 1'b1};

  always @(posedge clk) begin
    if (rst) begin
      wr_ptr_q <= {(AW + 1){1'b0}};
      rd_ptr_q <= {(AW + 1){1'b0}};
      cv_q     <= 1'b0;
      cidx_q   <= {XW{1'b0}};
      pre_q    <= 1'b0;
    end else begin
      if (wr_i) wr_ptr_q <= wr_ptr_q + 1'b1;
      if (re) begin
        rd_ptr_q <= rd_ptr_q + 1'b1;
        cv_q     <= 1'b1;
        cidx_q   <= {XW{1'b0}};
        pre_q    <= 1'b0;
      end else if (done) begin
        cv_q <= 1'b0;
      end else if (ch_fire) begin
        cidx_q <= cidx_inc;
        pre_q  <= (cidx_inc == d_lc);
      end
    end
  end

  // ---------------------------------------------------------------------------
  // storage: one RAM bank per lane, one descriptor RAM
  // ---------------------------------------------------------------------------
  wire [LANES*64-1:0] rwords;
  genvar g;
  generate
    for (g = 0; g < LANES; g = g + 1) begin : g_bank
      cov_engine_ram #(.WIDTH(64), .DEPTH(DEPTH), .AW(AW)) u_bank (
        .clk (clk),
        .we_i (wr_i), .waddr_i (wr_ptr_q[AW-1:0]), .wdata_i (wr_data_i[g*64 +: 64]),
        .re_i (re), .raddr_i (rd_ptr_q[AW-1:0]), .rdata_o (rwords[g*64 +: 64])
      );
    end
  endgenerate

  cov_engine_ram #(.WIDTH(DSW), .DEPTH(DEPTH), .AW(AW)) u_desc (
    .clk (clk),
    .we_i (wr_i), .waddr_i (wr_ptr_q[AW-1:0]),
    .wdata_i ({wr_last_i, w_lc, w_ln, wpos, wr_mask_i}),
    .re_i (re), .raddr_i (rd_ptr_q[AW-1:0]), .rdata_o (desc)
  );

  // ---------------------------------------------------------------------------
  // chunk select: word m of chunk c is the lane at position c*W + m = {c, m},
  // an AND-OR over the lanes (at most one lane matches). A function called where
  // the output register loads, so the select is evaluated (in Verilator) and
  // toggles (on silicon) only in the cycles a chunk is taken.
  // ---------------------------------------------------------------------------
  function [63:0] pick;
    input [LANES-1:0]    msk;
    input [LANES*PW-1:0] pos;
    input [LANES*64-1:0] words;
    input [31:0]         want;
    integer k;
    begin
      pick = 64'd0;
      for (k = 0; k < LANES; k = k + 1) begin
        if (msk[k] && ({{(32 - PW){1'b0}}, pos[k*PW +: PW]} == want))
          pick = pick | words[k*64 +: 64];
      end
    end
  endfunction

  // output register stage (cuts RAM read -> select -> gearbox into two cycles);
  // the data registers load only when a chunk is taken
  reg                o_valid_q, o_last_q;
  reg [CW-1:0]       o_n_q;
  wire [31:0]        cbase = {{(32 - XW){1'b0}}, cidx_q} << LW;
  assign o_ready = !o_valid_q || ch_ready_i;
  always @(posedge clk) begin
    if (rst) o_valid_q <= 1'b0;
    else if (o_ready) o_valid_q <= cv_q;
    if (ch_fire) begin
      o_n_q    <= c_n;
      o_last_q <= c_last;
    end
  end
  wire [W*64-1:0] o_data;
  genvar gm;
  generate
    for (gm = 0; gm < W; gm = gm + 1) begin : g_word
      reg [63:0] o_word_q;
      always @(posedge clk) begin
        if (ch_fire) o_word_q <= pick(d_msk, d_pos, rwords, cbase | gm);
      end
      assign o_data[gm*64 +: 64] = o_word_q;
    end
  endgenerate
  assign ch_valid_o = o_valid_q;
  assign ch_n_o     = o_n_q;
  assign ch_last_o  = o_last_q;
  assign ch_data_o  = o_data;

endmodule
`default_nettype wire
