`default_nettype none
// cov_engine_in: input stream of cov_engine -> operand buffers.
//
// Takes IN_WORDS 64-bit words a beat (s_axis, word w in bits [64w+63:64w], tkeep
// one byte lane per byte; the kept words of a beat come first) into a registered
// beat stage, decodes every word's buffer, bank and address in the following cycle
// into a registered write stage, and writes the words from there into the operand
// buffers one cycle later. Each buffer is banked so that the words of one beat
// always go to different RAMs (one write port each): no word waits for another.
// (The write lands a cycle after the watermarks show it; a read is issued at the
// earliest in the cycle after a watermark moves and reaches the RAM a cycle later,
// through cov_engine's registered read address: after the write. So the input
// buffers never see a read of a word in the cycle it is written, and are built
// without read/write collision logic, NO_RW_CHECK.)
//
// Stream order (rtl/README.md, Input stream):
//   [Padd, 9 words, row-major]                     shared mode only
//   record 0: dv_0 column-major (78), dd_0 column-major (18), [Padd_0 (9)]
//   Pv column-major: P[r, c] for c < N, r < 13     (13 N)
//   records 1 .. n-1 as record 0
// so that the L phase of feature 0 can consume Pv column by column while it
// streams in (watermarks feat_o, pv_cols_o, pv_done_o).
//
// Buffers and banking (W = IN_WORDS):
//   dv, dd  6 RAMs, one per row i; word (i, j) of feature k at k*13 + j / k*3 + j.
//           Column-major: the words of a beat have different rows (W <= 6).
//   Padd    6 RAMs: column c x parity of the global row g = 3k + r (per feature) or
//           r (shared), address g / 2. Two words of a beat in one column are 3
//           apart, i.e. in rows g and g + 1.
//   Pv      PVM = 2^ceil(log2(max(COLS, W))) RAMs; the word at Pv stream offset
//           p = 13c + r is in RAM p % PVM at p / PVM (dense). A beat has W <= PVM
//           consecutive offsets; the COLS words an L step reads (row j, columns
//           ct*COLS + b) are at p0 + 13b, p0 = 13 COLS ct + j: 13 is odd, so they
//           are in different RAMs too.
// Read ports (registered address, RAM output register: data 3 cycles after the
// stage-0 op, i.e. at stage 3 of cov_engine's op pipeline):
//   dv_ra_i / dd_ra_i / pa_row_i : stage-1 (registered) address / row g
//   pv_p0_i                     : stage-0 offset p0 (addresses registered here)
module cov_engine_in #(
  parameter integer IN_WORDS  = 1,
  parameter integer COLS      = 1,
  parameter integer MAX_N     = 64,
  parameter integer MAX_STATE = 613,
  parameter integer KW        = 7,
  parameter integer DV_A      = 10,
  parameter integer DD_A      = 8,
  parameter integer PV_PW     = 14      // width of pv_p0_i (holds 13 * MAX_STATE)
) (
  input  wire                   clk,
  input  wire                   rst,         // core reset (also input abort)
  input  wire                   start_i,     // job start: new packet
  input  wire [KW-1:0]          n_i,         // job parameters, stable from start_i + 1
  input  wire [15:0]            state_i,
  input  wire                   pf_i,
  input  wire [12:0]            dv_cols_i,
  input  wire                   packed_i,    // dv_k holds only the DV_COLS columns
  input  wire [6:0]             dv_words_i,  // dv words per record: 78, or 6 K packed

  input  wire [IN_WORDS*64-1:0] s_axis_tdata,
  input  wire [IN_WORDS*8-1:0]  s_axis_tkeep,
  input  wire                   s_axis_tvalid,
  output wire                   s_axis_tready,
  input  wire                   s_axis_tlast,

  // the registered beat, processed this cycle
  output wire                   beat_o,
  output wire                   beat_last_o,
  output wire [2:0]             beat_words_o,
  output wire                   beat_complete_o, // all expected words are in after it
  output wire                   beat_extra_o,    // it holds words beyond the expected
  input  wire                   write_i,         // write its words (input phase)
  // registered, the cycle after the beat: a skipped dv column word of it was not +-0
  output wire                   nz_o,

  // watermarks (registered)
  output wire [KW:0]            feat_o,          // complete feature records
  output wire [15:0]            pv_cols_o,       // complete Pv columns
  output wire                   pv_done_o,

  input  wire [DV_A-1:0]        dv_ra_i,
  input  wire [DD_A-1:0]        dd_ra_i,
  input  wire [DD_A-1:0]        pa_row_i,
  input  wire [PV_PW-1:0]       pv_p0_i,
  output wire [6*64-1:0]        dv_rd_o,
  output wire [6*64-1:0]        dd_rd_o,
  output wire [3*64-1:0]        pa_rd_o,
  output wire [COLS*64-1:0]     pv_rd_o
);

  localparam integer W    = IN_WORDS;
  localparam integer WCW  = 3;                            // word count width (0..4)
  localparam integer PVM  = (((COLS > W) ? COLS : W) <= 1) ? 1 :
                            (((COLS > W) ? COLS : W) <= 2) ? 2 :
                            (((COLS > W) ? COLS : W) <= 4) ? 4 : 8;
  localparam integer LPM  = (PVM > 1) ? $clog2(PVM) : 1;
  localparam integer PV_D = (13 * MAX_STATE + PVM - 1) / PVM;
  localparam integer PV_A = $clog2(PV_D);
  localparam integer DV_D = 13 * MAX_N;
  localparam integer DD_D = 3 * MAX_N;
  localparam integer PA_D = (3 * MAX_N + 1) / 2;
  localparam integer PA_A = (PA_D > 1) ? $clog2(PA_D) : 1;
  // 13^-1 mod PVM: which lane column b a Pv RAM serves for an L step
  localparam integer INV13 = (PVM == 8) ? 5 : (PVM == 1) ? 0 : 1;

  generate
    if ((W != 1) && (W != 2) && (W != 4)) begin : g_bad_in_words
      $error("cov_engine_in: IN_WORDS must be 1, 2 or 4");
    end
    if ((COLS != 1) && (COLS != 2) && (COLS != 3) && (COLS != 6)) begin : g_bad_cols
      $error("cov_engine_in: COLS must be 1, 2, 3 or 6");
    end
    if (PV_PW < $clog2(13 * MAX_STATE + 1)) begin : g_bad_pw
      $error("cov_engine_in: PV_PW too small for 13 * MAX_STATE");
    end
  endgenerate

  localparam [2:0] SEC_PAS = 3'd0, SEC_DV = 3'd1, SEC_DD = 3'd2, SEC_PAF = 3'd3,
                   SEC_PV = 3'd4, SEC_END = 3'd5;
  localparam [19:0] REM_END = 20'hFFFFF;

  // ---------------------------------------------------------------------------
  // handshake and registered beat
  // ---------------------------------------------------------------------------
  reg              tready_q;
  reg              bv_q, blast_q;
  reg [W*64-1:0]   bdata_q;
  reg [WCW-1:0]    bnw_q;
  reg [W-1:0]      bnz_q;       // word w is not +-0.0 (compared before the beat register)
  wire fire = s_axis_tvalid && tready_q;
  assign s_axis_tready = tready_q;

  reg [WCW-1:0] keep_cnt;
  reg [W-1:0]   word_nz;
  integer kw;
  always @* begin
    keep_cnt = {WCW{1'b0}};
    for (kw = 0; kw < W; kw = kw + 1) begin
      keep_cnt = keep_cnt + {{(WCW - 1){1'b0}}, s_axis_tkeep[8*kw]};
      word_nz[kw] = (s_axis_tdata[kw*64 +: 63] != 63'd0);
    end
  end

  always @(posedge clk) begin
    if (rst) begin
      tready_q <= 1'b0;
      bv_q     <= 1'b0;
    end else begin
      // ready from START until the beat with tlast (whatever error the packet has)
      if (start_i) tready_q <= 1'b1;
      else if (fire && s_axis_tlast) tready_q <= 1'b0;
      bv_q <= fire;
    end
    if (fire) begin
      bdata_q <= s_axis_tdata;
      bnw_q   <= keep_cnt;
      bnz_q   <= word_nz;
      blast_q <= s_axis_tlast;
    end
  end

  // ---------------------------------------------------------------------------
  // stream position: section, words left in it, (lo, hi) inside it, feature
  // ---------------------------------------------------------------------------
  // (lo, hi): PAS / PAF (c, r), lo period 3; DV / DD (i, j), period 6;
  // PV (r, c), period 13.
  reg [2:0]    sec_q;
  reg [19:0]   rem_q;
  reg          rem_hi_q;   // rem_q >= 8 (rem_q[19:3] != 0), kept with rem_q: the beat
                           // compares below look at rem_q[2:0] only
  reg [3:0]    lo_q;
  reg [15:0]   hi_q;
  reg [KW-1:0] k_q;
  reg [DV_A:0] dvb_q;      // 13 k
  reg [DV_A:0] dvb13_q;    // 13 (k + 1)
  reg [DD_A:0] ddb_q;      // 3 k
  reg [19:0]   pvcnt_q;    // Pv words so far
  reg [19:0]   pvlen_q;    // 13 N
  reg [KW:0]   feat_q;
  reg          pv_done_q;
  reg [15:0]   pvc_q;

  // Job parameters latched at start_i (the top passes the configuration at START,
  // its job registers later): nothing behind the START decode sits in the decode.
  reg        pf_q, packed_q;
  reg [6:0]  dvw_q;
  always @(posedge clk) begin
    if (start_i) begin
      pf_q     <= pf_i;
      packed_q <= packed_i;
      dvw_q    <= dv_words_i;
    end
  end
  // k_q + 1 == n and k_q == 0, registered one cycle behind k_q: they are read only in
  // a dd / Padd_k / Pv section (choosing the section after it), and k_q changes only
  // on entering a dv section, which lasts two beats or more (>= 6 words, W <= 4).
  reg last_k, k_zero;
  always @(posedge clk) begin
    last_k <= ({1'b0, k_q} + 1'b1 == {1'b0, n_i});
    k_zero <= (k_q == {KW{1'b0}});
  end

  // the section after the current one
  reg [2:0]  nsec;
  reg        nk_inc;       // the next section is dv of feature k + 1
  reg        rec_end;      // the current section ends a feature record
  always @* begin
    nk_inc  = 1'b0;
    rec_end = 1'b0;
    case (sec_q)
      SEC_PAS: nsec = SEC_DV;
      SEC_DV:  nsec = SEC_DD;
      SEC_DD, SEC_PAF: begin
        if ((sec_q == SEC_DD) && pf_q) begin
          nsec = SEC_PAF;
        end else begin
          rec_end = 1'b1;
          if (k_zero) nsec = SEC_PV;
          else if (last_k) nsec = SEC_END;
          else begin
            nsec = SEC_DV;
            nk_inc = 1'b1;
          end
        end
      end
      SEC_PV: begin
        if (last_k) nsec = SEC_END;
        else begin
          nsec = SEC_DV;
          nk_inc = 1'b1;
        end
      end
      default: nsec = SEC_END;
    endcase
  end

  function [19:0] sec_len(input [2:0] s, input [19:0] pvlen, input [6:0] dvw);
    case (s)
      SEC_PAS, SEC_PAF: sec_len = 20'd9;
      SEC_DV:           sec_len = {13'd0, dvw};
      SEC_DD:           sec_len = 20'd18;
      SEC_PV:           sec_len = pvlen;
      default:          sec_len = REM_END;
    endcase
  endfunction

  function [3:0] lo_period(input [2:0] s);
    case (s)
      SEC_PAS, SEC_PAF: lo_period = 4'd3;
      SEC_DV, SEC_DD:   lo_period = 4'd6;
      default:          lo_period = 4'd13;
    endcase
  endfunction

  // (lo, hi) + a (0 .. 4) in a section of lo period lp (>= 3: at most two carries)
  function [19:0] advance(input [3:0] lo, input [15:0] hi, input [2:0] a, input [3:0] lp);
    reg [4:0] s;
    begin
      s = {1'b0, lo} + {2'b00, a};
      if (s >= {lp, 1'b0})    advance = {hi + 16'd2, s[3:0] - {lp[2:0], 1'b0}};
      else if (s >= {1'b0, lp}) advance = {hi + 16'd1, s[3:0] - lp};
      else                    advance = {hi, s[3:0]};
    end
  endfunction

  reg  [3:0]  lp_q;        // lo_period(sec_q), registered with sec_q
  wire [3:0]  lp_cur  = lp_q;
  wire [3:0]  lp_nxt  = lo_period(nsec);
  wire        split   = !rem_hi_q && (bnw_q >= rem_q[2:0]);  // the beat reaches the section end
  wire [2:0]  over    = bnw_q - rem_q[2:0];         // words into the next section
  wire        to_end  = (nsec == SEC_END);
  assign beat_o          = bv_q;
  assign beat_last_o     = blast_q;
  assign beat_words_o    = bnw_q;
  assign beat_complete_o = (sec_q == SEC_END) || (to_end && split);
  assign beat_extra_o    = ((sec_q == SEC_END) && (bnw_q != 3'd0)) ||
                           (to_end && !rem_hi_q && (bnw_q > rem_q[2:0]));

  // ---------------------------------------------------------------------------
  // per-word decode
  // ---------------------------------------------------------------------------
  // Every field of a word is computed twice from registers, as if the word were in
  // the current section (_c) and as if it were in the next one (_n), addresses
  // included; whether it is (w_first: rem_q against the word's index) selects at the
  // end, so the rem_q compare is not in front of the address adders.
  reg [W-1:0]      w_ok;                  // word w is an expected word of the job
  reg [W*3-1:0]    w_sec;
  reg [W*4-1:0]    w_lo;
  reg [W*20-1:0]   w_pv;                  // Pv offset
  reg [W*DV_A-1:0] w_adv;                 // dv / dd buffer address, Padd row g
  reg [W*DD_A-1:0] w_add;
  reg [W*(DD_A+1)-1:0] w_gpa;
  reg [W-1:0]      w_nz;
  reg [W-1:0]      w_first;               // word w is in the current section
  /* verilator lint_off UNUSEDSIGNAL */
  reg [19:0]       adv_c, adv_n;          // (lo, hi) in either case (upper hi bits slack)
  reg [DV_A:0]     adv_c_a, adv_n_a;
  reg [DD_A:0]     add_c_a, add_n_a, gpa_c, gpa_n;
  /* verilator lint_on UNUSEDSIGNAL */
  reg [2:0]        wofs;
  reg              nz_c, nz_n;
  integer wi;
  always @* begin
    for (wi = 0; wi < W; wi = wi + 1) begin
      w_first[wi] = rem_hi_q || (wi[2:0] < rem_q[2:0]);
      wofs = wi[2:0] - rem_q[2:0];
      adv_c = advance(lo_q, hi_q, wi[2:0], lp_cur);
      adv_n = advance(4'd0, 16'd0, wofs, lp_nxt);
      // feature base: the next section's feature if it is dv of k + 1
      adv_c_a = dvb_q + {{(DV_A - 3){1'b0}}, adv_c[7:4]};
      adv_n_a = (nk_inc ? dvb13_q : dvb_q) + {{(DV_A - 3){1'b0}}, adv_n[7:4]};
      add_c_a = ddb_q + {{(DD_A - 1){1'b0}}, adv_c[5:4]};
      add_n_a = ddb_q + {{(DD_A - 1){1'b0}}, adv_n[5:4]};
      gpa_c   = ((sec_q == SEC_PAF) ? ddb_q : {(DD_A + 1){1'b0}}) +
                {{(DD_A - 1){1'b0}}, adv_c[5:4]};
      gpa_n   = ((nsec == SEC_PAF) ? ddb_q : {(DD_A + 1){1'b0}}) +
                {{(DD_A - 1){1'b0}}, adv_n[5:4]};
      // a skipped dv column (a packed stream holds none)
      nz_c = (sec_q == SEC_DV) && !dv_cols_i[adv_c[7:4]];
      nz_n = (nsec == SEC_DV) && !dv_cols_i[adv_n[7:4]];
      if (w_first[wi]) begin
        w_sec[wi*3 +: 3]            = sec_q;
        w_lo[wi*4 +: 4]             = adv_c[3:0];
        w_pv[wi*20 +: 20]           = pvcnt_q + {17'd0, wi[2:0]};
        w_adv[wi*DV_A +: DV_A]      = adv_c_a[DV_A-1:0];
        w_add[wi*DD_A +: DD_A]      = add_c_a[DD_A-1:0];
        w_gpa[wi*(DD_A+1) +: DD_A+1] = gpa_c;
        w_nz[wi]                    = nz_c;
      end else begin
        w_sec[wi*3 +: 3]            = nsec;
        w_lo[wi*4 +: 4]             = adv_n[3:0];
        w_pv[wi*20 +: 20]           = {17'd0, wofs};
        w_adv[wi*DV_A +: DV_A]      = adv_n_a[DV_A-1:0];
        w_add[wi*DD_A +: DD_A]      = add_n_a[DD_A-1:0];
        w_gpa[wi*(DD_A+1) +: DD_A+1] = gpa_n;
        w_nz[wi]                    = nz_n;
      end
      w_ok[wi] = (wi[2:0] < bnw_q) && (w_sec[wi*3 +: 3] != SEC_END);
      w_nz[wi] = w_nz[wi] && w_ok[wi] && !packed_q && bnz_q[wi];
    end
  end

  // ---------------------------------------------------------------------------
  // position update
  // ---------------------------------------------------------------------------
  wire [19:0] adv_cur = advance(lo_q, hi_q, bnw_q, lp_cur);
  wire [19:0] adv_nxt = advance(4'd0, 16'd0, over, lp_nxt);
  wire        upd     = bv_q && write_i;
  wire [19:0] rem_nx  = split ? sec_len(nsec, pvlen_q, dvw_q) - {17'd0, over}
                              : rem_q - {17'd0, bnw_q};
  always @(posedge clk) begin
    if (rst || start_i) begin
      // shared Padd first, or record 0 (pf_i: the job's PADD_MODE at start_i)
      sec_q     <= pf_i ? SEC_DV : SEC_PAS;
      lp_q      <= pf_i ? lo_period(SEC_DV) : lo_period(SEC_PAS);
      rem_q     <= pf_i ? {13'd0, dv_words_i} : 20'd9;
      rem_hi_q  <= pf_i ? (dv_words_i[6:3] != 4'd0) : 1'b1;
      dvb13_q   <= 'd13;
      lo_q      <= 4'd0;
      hi_q      <= 16'd0;
      k_q       <= {KW{1'b0}};
      dvb_q     <= {(DV_A + 1){1'b0}};
      ddb_q     <= {(DD_A + 1){1'b0}};
      pvcnt_q   <= 20'd0;
      feat_q    <= {(KW + 1){1'b0}};
      pv_done_q <= 1'b0;
      pvc_q     <= 16'd0;
    end else if (upd) begin
      rem_q    <= rem_nx;
      rem_hi_q <= (rem_nx[19:3] != 17'd0);
      if (!split) begin
        lo_q  <= adv_cur[3:0];
        hi_q  <= adv_cur[19:4];
        if (sec_q == SEC_PV) begin
          pvcnt_q <= pvcnt_q + {17'd0, bnw_q};
          pvc_q   <= adv_cur[19:4];
        end
      end else begin
        sec_q <= nsec;
        lp_q  <= lp_nxt;
        lo_q  <= adv_nxt[3:0];
        hi_q  <= adv_nxt[19:4];
        if (nk_inc) begin
          k_q   <= k_q + 1'b1;
          dvb_q   <= dvb13_q;
          dvb13_q <= dvb13_q + 'd13;
          ddb_q <= ddb_q + 'd3;
        end
        if (rec_end) feat_q <= feat_q + 1'b1;
        if (sec_q == SEC_PV) pv_done_q <= 1'b1;
        if (nsec == SEC_PV) begin
          pvcnt_q <= {17'd0, over};
          pvc_q   <= adv_nxt[19:4];
        end
      end
    end
  end
  // 13 N (state_i: N from start_i on; used from the end of record 0)
  always @(posedge clk) begin
    pvlen_q <= {1'b0, state_i, 3'd0} + {2'b00, state_i, 2'd0} + {4'd0, state_i};
  end

  assign feat_o    = feat_q;
  assign pv_cols_o = pvc_q;
  assign pv_done_o = pv_done_q;

  // ---------------------------------------------------------------------------
  // write stage: the decoded words of the beat, registered (the decode above ends
  // here; the bank selects below are one compare from these registers)
  // ---------------------------------------------------------------------------
  reg [W-1:0]          q_ok;              // word w is written (an expected word, upd)
  reg [W*3-1:0]        q_sec;
  reg [W*4-1:0]        q_lo;
  reg [W*20-1:0]       q_pv;
  reg [W*DV_A-1:0]     q_adv;
  reg [W*DD_A-1:0]     q_add;
  reg [W*(DD_A+1)-1:0] q_gpa;
  reg [W*64-1:0]       q_data;
  reg                  nz_q;
  always @(posedge clk) begin
    if (rst) begin
      q_ok <= {W{1'b0}};
      nz_q <= 1'b0;
    end else begin
      q_ok <= w_ok & {W{upd}};
      nz_q <= upd && (|w_nz);
    end
    q_sec  <= w_sec;
    q_lo   <= w_lo;
    q_pv   <= w_pv;
    q_adv  <= w_adv;
    q_add  <= w_add;
    q_gpa  <= w_gpa;
    q_data <= bdata_q;
  end
  assign nz_o = nz_q;

  // ---------------------------------------------------------------------------
  // buffer writes: every RAM takes the (at most one) word of the write stage
  // aimed at it
  // ---------------------------------------------------------------------------
  reg [5:0]        dv_we, dd_we;
  reg [6*DV_A-1:0] dv_wa;
  reg [6*DD_A-1:0] dd_wa;
  reg [6*64-1:0]   dv_wd, dd_wd;
  reg [5:0]        pa_we;                 // bank 2c + parity
  reg [6*PA_A-1:0] pa_wa;
  reg [6*64-1:0]   pa_wd;
  reg [PVM-1:0]    pv_we;
  reg [PVM*PV_A-1:0] pv_wa;
  reg [PVM*64-1:0] pv_wd;
  /* verilator lint_off UNUSEDSIGNAL */
  reg [19:0]       p_w;                   // (upper bits slack)
  reg [DD_A:0]     g_pa;
  /* verilator lint_on UNUSEDSIGNAL */
  reg [3:0]        lo_w;
  reg [2:0]        s_w;
  reg [DV_A-1:0]   a_dv;
  reg [DD_A-1:0]   a_dd;
  integer wj, bk;
  always @* begin
    bk = 0;  // assigned on every path: Yosys would keep a latch for it otherwise
    dv_we = 6'd0; dd_we = 6'd0; pa_we = 6'd0; pv_we = {PVM{1'b0}};
    // address and data default to word 0's (a RAM whose enable is low ignores them;
    // no zeroing mux in front of the block RAM ports)
    dv_wa = {6{q_adv[DV_A-1:0]}}; dd_wa = {6{q_add[DD_A-1:0]}};
    pa_wa = {6{q_gpa[PA_A:1]}};
    pv_wa = {PVM{(PVM == 1) ? q_pv[PV_A-1:0] : q_pv[LPM +: PV_A]}};
    dv_wd = {6{q_data[63:0]}}; dd_wd = {6{q_data[63:0]}}; pa_wd = {6{q_data[63:0]}};
    pv_wd = {PVM{q_data[63:0]}};
    for (wj = 0; wj < W; wj = wj + 1) begin
      s_w  = q_sec[wj*3 +: 3];
      lo_w = q_lo[wj*4 +: 4];
      p_w  = q_pv[wj*20 +: 20];
      a_dv = q_adv[wj*DV_A +: DV_A];
      a_dd = q_add[wj*DD_A +: DD_A];
      g_pa = q_gpa[wj*(DD_A+1) +: DD_A+1];
      if (q_ok[wj]) begin
        for (bk = 0; bk < 6; bk = bk + 1) begin
          if ((s_w == SEC_DV) && (lo_w == bk[3:0])) begin
            dv_we[bk] = 1'b1;
            dv_wa[bk*DV_A +: DV_A] = a_dv;
            dv_wd[bk*64 +: 64] = q_data[wj*64 +: 64];
          end
          if ((s_w == SEC_DD) && (lo_w == bk[3:0])) begin
            dd_we[bk] = 1'b1;
            dd_wa[bk*DD_A +: DD_A] = a_dd;
            dd_wd[bk*64 +: 64] = q_data[wj*64 +: 64];
          end
          if (((s_w == SEC_PAS) || (s_w == SEC_PAF)) && ({lo_w[2:0], g_pa[0]} == bk[3:0])) begin
            pa_we[bk] = 1'b1;
            pa_wa[bk*PA_A +: PA_A] = g_pa[PA_A:1];
            pa_wd[bk*64 +: 64] = q_data[wj*64 +: 64];
          end
        end
        for (bk = 0; bk < PVM; bk = bk + 1) begin
          if ((s_w == SEC_PV) && ((p_w[LPM-1:0] == bk[LPM-1:0]) || (PVM == 1))) begin
            pv_we[bk] = 1'b1;
            pv_wa[bk*PV_A +: PV_A] = (PVM == 1) ? p_w[PV_A-1:0] : p_w[LPM +: PV_A];
            pv_wd[bk*64 +: 64] = q_data[wj*64 +: 64];
          end
        end
      end
    end
  end

  // ---------------------------------------------------------------------------
  // Pv read addresses (stage 0 -> registered) and lane-column rotation
  // ---------------------------------------------------------------------------
  reg [PVM*PV_A-1:0] pv_ra_d;
  reg [PVM*PV_A-1:0] pv_ra_q;
  /* verilator lint_off UNUSEDSIGNAL */
  reg [PV_PW+6:0]    pe;                   // p0 + 13 b (upper bits slack)
  /* verilator lint_on UNUSEDSIGNAL */
  reg [LPM-1:0]      bsel;
  integer pm;
  always @* begin
    for (pm = 0; pm < PVM; pm = pm + 1) begin
      // lane column served by RAM pm: b = (pm - p0) * 13^-1 mod PVM
      bsel = (pm[LPM-1:0] - pv_p0_i[LPM-1:0]) * INV13[LPM-1:0];
      pe = {7'd0, pv_p0_i} + ({{(PV_PW + 7 - LPM){1'b0}}, bsel} * 13);
      pv_ra_d[pm*PV_A +: PV_A] = (PVM == 1) ? pe[PV_A-1:0] : pe[LPM +: PV_A];
    end
  end
  reg [LPM-1:0] rot1_q, rot2_q, rot3_q;    // p0 % PVM at stages 1, 2, 3
  reg           par2_q, par3_q;            // Padd row parity at stages 2, 3
  always @(posedge clk) begin
    pv_ra_q <= pv_ra_d;
    rot1_q  <= (PVM == 1) ? {LPM{1'b0}} : pv_p0_i[LPM-1:0];
    rot2_q  <= rot1_q;
    rot3_q  <= rot2_q;
    par2_q  <= pa_row_i[0];
    par3_q  <= par2_q;
  end

  // ---------------------------------------------------------------------------
  // RAMs
  // ---------------------------------------------------------------------------
  wire [PVM*64-1:0] pv_bank;
  wire unused_in = ^{rot3_q};   // a single Pv RAM (PVM = 1) needs no rotation
  wire [6*64-1:0]   pa_bank;
  genvar b;
  generate
    for (b = 0; b < 6; b = b + 1) begin : g_row
      cov_engine_ram #(.WIDTH(64), .DEPTH(DV_D), .AW(DV_A), .OUT_REG(1), .NO_RW_CHECK(1)) u_dv (
        .clk (clk), .we_i (dv_we[b]), .waddr_i (dv_wa[b*DV_A +: DV_A]),
        .wdata_i (dv_wd[b*64 +: 64]),
        .re_i (1'b1), .raddr_i (dv_ra_i), .rdata_o (dv_rd_o[b*64 +: 64])
      );
      cov_engine_ram #(.WIDTH(64), .DEPTH(DD_D), .AW(DD_A), .OUT_REG(1), .NO_RW_CHECK(1)) u_dd (
        .clk (clk), .we_i (dd_we[b]), .waddr_i (dd_wa[b*DD_A +: DD_A]),
        .wdata_i (dd_wd[b*64 +: 64]),
        .re_i (1'b1), .raddr_i (dd_ra_i), .rdata_o (dd_rd_o[b*64 +: 64])
      );
      // Padd bank b: column b / 2, row parity b % 2
      cov_engine_ram #(.WIDTH(64), .DEPTH(PA_D), .AW(PA_A), .OUT_REG(1), .NO_RW_CHECK(1)) u_pa (
        .clk (clk), .we_i (pa_we[b]), .waddr_i (pa_wa[b*PA_A +: PA_A]),
        .wdata_i (pa_wd[b*64 +: 64]),
        .re_i (1'b1), .raddr_i (pa_row_i[PA_A:1]), .rdata_o (pa_bank[b*64 +: 64])
      );
    end
    for (b = 0; b < 3; b = b + 1) begin : g_pa_sel
      assign pa_rd_o[b*64 +: 64] = par3_q ? pa_bank[(2*b + 1)*64 +: 64] : pa_bank[2*b*64 +: 64];
    end
    for (b = 0; b < PVM; b = b + 1) begin : g_pv
      cov_engine_ram #(.WIDTH(64), .DEPTH(PV_D), .AW(PV_A), .OUT_REG(1), .NO_RW_CHECK(1)) u_ram (
        .clk (clk), .we_i (pv_we[b]), .waddr_i (pv_wa[b*PV_A +: PV_A]),
        .wdata_i (pv_wd[b*64 +: 64]),
        .re_i (1'b1), .raddr_i (pv_ra_q[b*PV_A +: PV_A]), .rdata_o (pv_bank[b*64 +: 64])
      );
    end
    // lane column b reads RAM (p0 + 13 b) % PVM
    for (b = 0; b < COLS; b = b + 1) begin : g_pv_sel
      if (PVM == 1) begin : g_one
        assign pv_rd_o[b*64 +: 64] = pv_bank[63:0];
      end else begin : g_rot
        localparam integer OFSI = (13 * b) % PVM;
        localparam [LPM-1:0] OFS = OFSI[LPM-1:0];
        wire [LPM-1:0] sel = rot3_q + OFS;
        assign pv_rd_o[b*64 +: 64] = pv_bank[sel*64 +: 64];
      end
    end
  endgenerate

endmodule
`default_nettype wire
