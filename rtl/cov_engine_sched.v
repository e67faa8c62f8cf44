`default_nettype none
// cov_engine_sched: tile and group scheduler of cov_engine.
//
// A tile is ROWS x COLS chains that share broadcast operands; a group is G
// (= FP_ADD_LATENCY + 1, the lanes' accumulation loop) consecutive tiles of one
// phase. A group of S-step chains
// issues for S*G cycles: step s of tile g at cycle s*G + g (an empty slot of a
// partial group is a bubble), so each lane's adder output returns exactly when
// the next product of the same chain arrives. Groups follow each other without
// a bubble unless
//   * the next group needs results of the previous phase (first group of D
//     and of F): it waits until every issued op has written its result;
//   * the result tile buffer has fewer free slots than the group's L / F tiles.
//
// Phases and tile order (also the output order, see rtl/README.md):
// (K = kcols_i = 13 unless the host marks all-zero dv columns, see DV_COLS)
//   L: k < n,  ct < ceil(N/COLS), rt < 6/ROWS          K steps
//   T: k < n,  ct < ceil(3/COLS), rt < 6/ROWS           3 steps
//   D: k < n,  ct < 6/COLS,       rt < 6/ROWS           3 steps (tiles wholly
//      above the diagonal skipped)
//   F: k < n, j <= k, ct < 6/COLS, rt < 6/ROWS         K steps, K+1 when the
//      group holds a tile of a diagonal block (step K adds D_k, or +0.0)
// The tile generator fills the next group while the current one executes.
module cov_engine_sched #(
  parameter integer ROWS      = 6,
  parameter integer COLS      = 6,
  parameter integer G         = 5,      // interleave: chains per lane, the accumulation loop
  parameter integer OPD       = 1,      // op (stage 0) to multiplier issue, cycles
  parameter integer KW        = 7,      // feature index width
  parameter integer CTW       = 10,     // column tile index width
  parameter integer FW        = 12,     // free result-slot count width
  // per-feature words of the kept results (row banks): S_k, T_k, D_k
  parameter integer SW        = 13,
  parameter integer TW        = 3,
  parameter integer DW        = 6,
  parameter integer BW        = 10,     // buffer address width of the bases below
  parameter integer PW        = 14      // Pv stream offset width (holds 13 * MAX_STATE)
) (
  input  wire                  clk,
  input  wire                  rst,

  input  wire                  start_i,    // job start: restart the generator
  input  wire [KW-1:0]         nlast_i,    // n - 1 (n >= 1 features), stable during the job
  input  wire [15:0]           state_i,    // N (>= 13), stable during the job
  input  wire [3:0]            kcols_i,    // chain length K of L and F (1..13), stable
  input  wire                  go_i,       // inputs are in: execution may start
  input  wire [FW-1:0]         ofree_i,    // free result buffer tiles (not reserved)

  // the next group (waiting to start): phase, feature and column end (gcol +
  // COLS) of its last tile, for the input watermark gate (go_i)
  output wire [1:0]            nxt_phase_o,
  output wire [KW-1:0]         nxt_k_o,
  output wire [15:0]           nxt_cole_o,

  output wire                  grp_start_o,
  output wire [FW-1:0]         grp_words_o, // result tiles of the group (L and F)

  // stage-0 op
  output wire                  op_valid_o,
  output wire [1:0]            op_phase_o, // 0 L, 1 T, 2 D, 3 F
  output wire [3:0]            op_step_o,
  output wire                  op_first_o,
  output wire                  op_last_o,
  output wire                  op_byp_o,
  output wire                  op_diag_o,
  // buffer address bases of the op's tile (feature multiples counted by the
  // generator, so the datapath adds a step offset and multiplies nothing):
  //   rb1: L 13k (dv_k), T / D 3k (dd_k), F 13j (dv_j)
  //   rb2: D TW k (T_k), F SW k (S_k), L / T 0
  //   wa:  the tile's kept-result word: L SW k + ct (S_k), T TW k + ct (T_k),
  //        D and F DW k + ct (D_k written, D_k read by the bypass step)
  output wire [BW-1:0]         op_rb1_o,
  output wire [BW-1:0]         op_rb2_o,
  output wire [BW-1:0]         op_wa_o,
  output wire                  op_keep_o,  // L: ct < SW (the tile's columns are S_k's)
  // L: Pv stream offset of the tile's first column, 13 COLS ct (Pv is column-major
  // in its buffer, row j of column c at 13 c + j; counted along with ct)
  output wire [PW-1:0]         op_pvb_o,
  output wire [CTW-1:0]        op_ct_o,
  output wire [2:0]            op_rt_o,
  output wire [ROWS*COLS-1:0]  op_mask_o,
  output wire                  op_jlast_o, // the op's tile is the job's last (F) tile

  output wire [1:0]            phase_o,    // phase of the executing group
  output wire                  done_o      // all issued and all results written
);

  // (fp_latency.vh declares both latencies; the interleave G comes from the top)
  /* verilator lint_off UNUSEDPARAM */
  `include "fp_latency.vh"
  /* verilator lint_on UNUSEDPARAM */

  localparam integer LANES = ROWS * COLS;
  localparam integer GW    = (G > 1) ? $clog2(G) : 1;
  localparam integer PD    = OPD + FP_MUL_LATENCY + G;  // op to result (see cov_engine_lanes)
  localparam integer RT_N  = 6 / ROWS;
  localparam integer CT_T  = (3 + COLS - 1) / COLS;
  localparam integer CT_6  = 6 / COLS;

  localparam [1:0] PH_L = 2'd0, PH_T = 2'd1, PH_D = 2'd2, PH_F = 2'd3;
  localparam integer  K13 = 13, K3 = 3;
  localparam [BW-1:0] B13 = K13[BW-1:0], B3 = K3[BW-1:0];
  localparam [BW-1:0] BSW = SW[BW-1:0], BTW = TW[BW-1:0], BDW = DW[BW-1:0];

  generate
    if (!(((ROWS == 1) || (ROWS == 2) || (ROWS == 3)) && (COLS == 1)) &&
        !((ROWS == 6) && ((COLS == 1) || (COLS == 2) || (COLS == 3) || (COLS == 6))))
      begin : g_bad_geometry
      $error("cov_engine_sched: lane grid must be 1x1, 2x1, 3x1 or 6 x (1, 2, 3, 6)");
    end
    if ((OPD < 1) || (KW < 1) || (CTW < 3) || (FW < 2)) begin : g_bad_widths
      $error("cov_engine_sched: OPD >= 1, KW >= 1, CTW >= 3 and FW >= 2 required");
    end
  endgenerate

  // ---------------------------------------------------------------------------
  // tile generator
  // ---------------------------------------------------------------------------
  reg  [1:0]     gph_q;
  reg            gdone_q;
  reg  [KW-1:0]  gk_q, gj_q;
  // multiples of k and j, counted along with them (no multiplier)
  reg  [BW-1:0]  gk13_q, gj13_q, gk3_q, gks_q, gkt_q, gkd_q;
  reg  [CTW-1:0] gct_q;
  reg  [PW-1:0]  gpvb_q;         // 13 COLS gct (Pv offset of the tile's first column)
  reg  [2:0]     grt_q;
  reg  [15:0]    gcol_q;         // gct * COLS (first column of the tile)
  reg  [15:0]    gcole_q;        // gcol + COLS (counted, no multiplier or divider)
  reg            need_drain_q;

  localparam [15:0] COLS16 = COLS[15:0];
  localparam integer PVB_I = 13 * COLS;
  localparam [PW-1:0] PVB_STEP = PVB_I[PW-1:0];
  wire last_rt = (grt_q == RT_N[2:0] - 3'd1);
  // L: the tile reaches column N (gcole >= N), registered when gcole is stepped
  // (lct_q), so no 16-bit compare sits in front of the counter updates
  reg  lct_q;
  wire [16:0] gcole_nx = {1'b0, gcole_q} + {1'b0, COLS16};
  wire last_ct = (gph_q == PH_L) ? lct_q :
                 (gph_q == PH_T) ? (gct_q == CT_T[CTW-1:0] - 1'b1)
                                 : (gct_q == CT_6[CTW-1:0] - 1'b1);
  wire last_j  = (gph_q != PH_F) || (gj_q == gk_q);
  wire last_k  = (gk_q == nlast_i);
  wire ph_end  = last_rt && last_ct && last_j && last_k;
  wire g_diag  = (gph_q == PH_D) || ((gph_q == PH_F) && (gj_q == gk_q));
  // diagonal block: the first row tile of the next column tile holding an i >= l
  // lane, gcole / ROWS (columns < 6 there; written out, no divider)
  wire [2:0] ce3      = gcole_q[2:0];
  wire [2:0] rt_first = (ROWS == 1) ? ce3 :
                        (ROWS == 2) ? {1'b0, ce3[2:1]} :
                        (ROWS == 3) ? ((ce3 >= 3'd6) ? 3'd2 : (ce3 >= 3'd3) ? 3'd1 : 3'd0)
                                    : {2'b00, ce3 >= 3'd6};
  // first row of the tile, grt * ROWS (< 6; ROWS = 6 has one row tile)
  wire [2:0] grt_row  = (ROWS == 1) ? grt_q :
                        (ROWS == 2) ? {grt_q[1:0], 1'b0} :
                        (ROWS == 3) ? {grt_q[1:0], 1'b0} + grt_q : 3'd0;

  // lane mask of the generator's tile
  reg [LANES-1:0] gmask;
  integer r, c;
  reg [16:0] col;
  reg [16:0] row;
  always @* begin
    gmask = {LANES{1'b0}};
    for (c = 0; c < COLS; c = c + 1) begin
      for (r = 0; r < ROWS; r = r + 1) begin
        col = {1'b0, gcol_q} + c[16:0];
        row = {14'd0, grt_row} + r[16:0];
        case (gph_q)
          PH_L:    gmask[c*ROWS + r] = (col < {1'b0, state_i});
          PH_T:    gmask[c*ROWS + r] = (col < 17'd3);
          default: gmask[c*ROWS + r] = !g_diag || (row >= col);
        endcase
      end
    end
  end
  // a tile without a result lane can only be a diagonal D / F tile lying wholly
  // above the diagonal (L and T tiles always hold a column < N, < 3): its last
  // row, grt*ROWS + ROWS - 1, is above its first column (gcol < 6 there). Kept
  // apart from gmask, so no N compare is in the group-buffer write enables.
  localparam integer ROWS_M1_I = ROWS - 1;
  localparam [3:0]   ROWS_M1   = ROWS_M1_I[3:0];
  wire g_skip = g_diag && ({1'b0, grt_row} + ROWS_M1 < {1'b0, gcol_q[2:0]});

  // the tile's buffer address bases (see the port list)
  wire [BW-1:0] g_rb1 = (gph_q == PH_L) ? gk13_q : (gph_q == PH_F) ? gj13_q : gk3_q;
  wire [BW-1:0] g_rb2 = (gph_q == PH_D) ? gkt_q : (gph_q == PH_F) ? gks_q : {BW{1'b0}};
  wire [BW-1:0] g_wb  = (gph_q == PH_L) ? gks_q : (gph_q == PH_T) ? gkt_q : gkd_q;
  // (L tiles with ct >= SW keep nothing: their wa is not used)
  /* verilator lint_off UNUSEDSIGNAL */
  wire [BW+CTW-1:0] g_ct_x = {{BW{1'b0}}, gct_q};
  /* verilator lint_on UNUSEDSIGNAL */
  wire [BW-1:0] g_ct  = g_ct_x[BW-1:0];
  wire [BW-1:0] g_wa  = g_wb + g_ct;
  wire          g_keep = (gct_q < SW[CTW-1:0]);
  wire g_out  = (gph_q == PH_L) || (gph_q == PH_F);   // the tile's results are sent

  // Group buffers: two banks of G tile entries (ping-pong). The generator fills the
  // next group into bank !cur_q while the current group executes from bank cur_q; a
  // group start flips cur_q, so it copies nothing (its fan-out stays small).
  // An entry: {rb1, rb2, wa, keep, ct, pvb, rt, mask, diag, jlast}.
  localparam integer EW = 3 * BW + 1 + CTW + PW + 3 + LANES + 2;
  reg [G*EW-1:0]    bank0_q, bank1_q;
  reg               cur_q;
  reg [GW:0]        ncnt_q;
  reg [1:0]         nph_q;
  reg               nany_diag_q;
  reg [FW-1:0]      nwords_q;
  reg               nready_q;
  reg               ndrain_q;
  reg  [KW-1:0]     nkl_q;         // feature of its last tile
  reg  [15:0]       ncel_q;        // column end of its last tile

  // current group
  reg [GW:0]        ccnt_q;
  reg [1:0]         cph_q;
  reg [3:0]         clast_q;      // the group's last step (steps - 1)
  reg               fits_q;       // the ready next group fits the free result slots
  reg               run_q;
  reg [3:0]         es_q;
  reg [GW-1:0]      eg_q;

  localparam integer AGW = $clog2(PD + 1);
  localparam [AGW-1:0] AGE_MAX = PD[AGW-1:0];
  localparam [AGW-1:0] AGE_DRAINED = AGE_MAX - 1'b1;
  localparam [GW-1:0]  G_LAST = G[GW-1:0] - 1'b1;
  localparam [GW:0]    G_FULL = G[GW:0];
  reg [AGW-1:0] age_q;     // cycles since the last valid op (saturating)

  wire op_valid  = run_q && ({1'b0, eg_q} < ccnt_q);
  wire drained   = (age_q >= AGE_DRAINED) && !op_valid;
  wire end_group = run_q && (es_q == clast_q) && (eg_q == G_LAST);
  // fits_q compares last cycle's free slots with the ready group's tiles: the
  // slots only grow between loads (a load reserves, and clears nready_q, so the
  // compare after it is not used), and nwords_q is final once nready_q is set
  wire can_load  = nready_q && go_i && (!ndrain_q || drained) && fits_q;
  wire load      = can_load && (!run_q || end_group);

  wire gen_step  = !gdone_q && !nready_q;
  wire gen_write = gen_step && !g_skip;
  wire [GW:0] ncnt_after = ncnt_q + {{GW{1'b0}}, gen_write};
  wire [GW-1:0] wi = ncnt_q[GW-1:0];

  always @(posedge clk) begin
    if (rst || start_i) begin
      gph_q        <= PH_L;
      gdone_q      <= !start_i;  // a START wins over a reset in the same cycle
      gk_q         <= {KW{1'b0}};
      gj_q         <= {KW{1'b0}};
      gk13_q       <= {BW{1'b0}};
      gj13_q       <= {BW{1'b0}};
      gk3_q        <= {BW{1'b0}};
      gks_q        <= {BW{1'b0}};
      gkt_q        <= {BW{1'b0}};
      gkd_q        <= {BW{1'b0}};
      gct_q        <= {CTW{1'b0}};
      gpvb_q       <= {PW{1'b0}};
      gcol_q       <= 16'd0;
      gcole_q      <= COLS16;
      lct_q        <= 1'b0;      // COLS <= 6 < 13 <= N
      grt_q        <= 3'd0;
      need_drain_q <= 1'b0;
      ncnt_q       <= {(GW + 1){1'b0}};
      nany_diag_q  <= 1'b0;
      nwords_q     <= {FW{1'b0}};
      nready_q     <= 1'b0;
      ndrain_q     <= 1'b0;
      nph_q        <= PH_L;
      run_q        <= 1'b0;
      es_q         <= 4'd0;
      eg_q         <= {GW{1'b0}};
      ccnt_q       <= {(GW + 1){1'b0}};
      cph_q        <= PH_L;
      clast_q      <= 4'd12;
      fits_q       <= 1'b0;
      age_q        <= AGE_MAX;
      cur_q        <= 1'b0;
    end else begin
      // ---- generator
      if (gen_step) begin
        if (gen_write) begin
          ncnt_q <= ncnt_after;
          nph_q  <= gph_q;
          nkl_q  <= gk_q;
          ncel_q <= gcole_q;
          if (ncnt_q == 0) begin
            ndrain_q     <= need_drain_q;
            need_drain_q <= 1'b0;
            nany_diag_q  <= (gph_q == PH_F) && g_diag;
            nwords_q     <= {{(FW - 1){1'b0}}, g_out};
          end else begin
            nany_diag_q  <= nany_diag_q || ((gph_q == PH_F) && g_diag);
            nwords_q     <= nwords_q + {{(FW - 1){1'b0}}, g_out};
          end
        end
        if ((ncnt_after == G_FULL) || (ph_end && (ncnt_after != 0))) nready_q <= 1'b1;
        // advance the tile counters
        if (!last_rt) begin
          grt_q <= grt_q + 3'd1;
        end else begin
          grt_q <= 3'd0;
          if (!last_ct) begin
            gct_q   <= gct_q + {{(CTW - 1){1'b0}}, 1'b1};
            gpvb_q  <= gpvb_q + PVB_STEP;
            gcol_q  <= gcole_q;
            gcole_q <= gcole_nx[15:0];
            lct_q   <= (gcole_nx >= {1'b0, state_i});
            // diagonal block: start at the first row tile holding an i >= l lane
            grt_q <= g_diag ? rt_first : 3'd0;
          end else begin
            gct_q   <= {CTW{1'b0}};
            gpvb_q  <= {PW{1'b0}};
            gcol_q  <= 16'd0;
            gcole_q <= COLS16;
            lct_q   <= 1'b0;
            if (!last_j) begin
              gj_q   <= gj_q + {{(KW - 1){1'b0}}, 1'b1};
              gj13_q <= gj13_q + B13;
            end else begin
              gj_q   <= {KW{1'b0}};
              gj13_q <= {BW{1'b0}};
              if (!last_k) begin
                gk_q   <= gk_q + {{(KW - 1){1'b0}}, 1'b1};
                gk13_q <= gk13_q + B13;
                gk3_q  <= gk3_q + B3;
                gks_q  <= gks_q + BSW;
                gkt_q  <= gkt_q + BTW;
                gkd_q  <= gkd_q + BDW;
              end else begin
                gk_q   <= {KW{1'b0}};
                gk13_q <= {BW{1'b0}};
                gk3_q  <= {BW{1'b0}};
                gks_q  <= {BW{1'b0}};
                gkt_q  <= {BW{1'b0}};
                gkd_q  <= {BW{1'b0}};
                if (gph_q == PH_F) gdone_q <= 1'b1;
                gph_q <= gph_q + 2'd1;
                need_drain_q <= (gph_q == PH_T) || (gph_q == PH_D);
              end
            end
          end
        end
      end

      // ---- executor
      if (load) begin
        ccnt_q   <= ncnt_q;
        cph_q    <= nph_q;
        clast_q  <= (nph_q == PH_T || nph_q == PH_D) ? 4'd2 :
                    (nany_diag_q ? kcols_i : kcols_i - 4'd1);
        run_q    <= 1'b1;
        es_q     <= 4'd0;
        eg_q     <= {GW{1'b0}};
        nready_q <= 1'b0;
        ncnt_q   <= {(GW + 1){1'b0}};
        cur_q    <= !cur_q;
      end else if (end_group) begin
        run_q <= 1'b0;
      end else if (run_q) begin
        if (eg_q == G_LAST) begin
          eg_q <= {GW{1'b0}};
          es_q <= es_q + 4'd1;
        end else begin
          eg_q <= eg_q + {{(GW - 1){1'b0}}, 1'b1};
        end
      end

      fits_q <= nready_q && (ofree_i >= nwords_q);
      if (op_valid) age_q <= {AGW{1'b0}};
      else if (age_q != AGE_MAX) age_q <= age_q + 1'b1;
    end
  end

  // Bank entries have no reset: they are written before they are used. The next
  // group's entry wi is written through a decoded enable per entry (constant
  // part-selects: a variable one with a width that is not a power of two costs a
  // multiplier and a shifter). The current bank rotates by one entry each cycle the
  // group executes, so the op's tile is always entry 0 (no read mux on the op
  // path): eg_q runs 0 .. G-1 per step and G rotations restore the order. (A group
  // starts only when none runs or at end_group, when the bank no longer rotates.)
  wire [EW-1:0] g_entry = {g_rb1, g_rb2, g_wa, g_keep, gct_q, gpvb_q, grt_q, gmask, g_diag,
                           (gph_q == PH_F) && ph_end};
  // (a write in a reset cycle is harmless: the entries are rewritten before use)
  wire cur_rot = run_q && !end_group;
  wire bwr     = gen_write;
  integer we;
  always @(posedge clk) begin
    for (we = 0; we < G; we = we + 1) begin
      if (bwr && cur_q && (wi == we[GW-1:0])) bank0_q[we*EW +: EW] <= g_entry;
      if (bwr && !cur_q && (wi == we[GW-1:0])) bank1_q[we*EW +: EW] <= g_entry;
    end
    if (cur_rot && !cur_q) bank0_q <= {bank0_q[EW-1:0], bank0_q[G*EW-1:EW]};
    if (cur_rot && cur_q)  bank1_q <= {bank1_q[EW-1:0], bank1_q[G*EW-1:EW]};
  end
  wire [EW-1:0] c_entry = cur_q ? bank1_q[EW-1:0] : bank0_q[EW-1:0];

  // stage-0 op
  assign op_valid_o  = op_valid;
  assign op_phase_o  = cph_q;
  assign op_step_o   = es_q;
  assign op_first_o  = (es_q == 4'd0);
  assign op_last_o   = (es_q == clast_q);
  assign op_byp_o    = (cph_q == PH_F) && (es_q == kcols_i);
  assign {op_rb1_o, op_rb2_o, op_wa_o, op_keep_o, op_ct_o, op_pvb_o, op_rt_o, op_mask_o,
          op_diag_o, op_jlast_o} = c_entry;
  assign grp_start_o = load;
  assign nxt_phase_o = nph_q;
  assign nxt_k_o     = nkl_q;
  assign nxt_cole_o  = ncel_q;
  assign grp_words_o = nwords_q;
  assign phase_o     = cph_q;
  assign done_o      = gdone_q && !nready_q && !run_q && (age_q >= AGE_DRAINED);

endmodule
`default_nettype wire
