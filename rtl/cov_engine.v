`default_nettype none
// cov_engine: covariance augmentation engine (top).
//
// For a prior P (N x N) and n new features it computes, in binary64 and in the
// evaluation order of docs/design.md section 3,
//   L_k  = dv_k Pv                 (6 x N, Pv = P[0:13, :])
//   F_kj = (dv_k P_vv) dv_j'       (k > j)
//   F_kk = (dv_k P_vv) dv_k' + dd_k Padd_k dd_k'   (lower triangle)
// and streams L_k and the lower triangle of the new block out while it
// computes. Register map, stream formats and the cycle model: rtl/README.md.
//
// Structure: AXI4-Lite register file (cov_engine_regs), input stream ->
// operand buffers (Pv, dv, dd, Padd), tile scheduler (cov_engine_sched), ROWS x
// COLS MAC lanes (cov_engine_lanes), kept intermediates S_k = dv_k P_vv, T_k =
// dd_k Padd_k and D_k, and the result path: tile buffer with one RAM bank per
// lane and serialiser (cov_engine_obuf), gearbox to OUT_WORDS-word beats
// (cov_engine_opack) and a registered AXI4-Stream skid buffer (cov_engine_skid).
//
// Pipeline of one op (one step of one tile), stage numbers from the scheduler:
//   0          scheduler op; buffer read addresses computed and registered
//   1          buffer RAM read (registered address)
//   2          RAM read register -> RAM output register
//   3          RAM output register -> operand routing -> per-lane operand registers
//   4 (OPD)    per-lane operand registers -> fp_mul issue
//   OPD+Lm     adder input registers loaded (x = feedback or +0.0, y = product
//              or D_k / +0.0; D_k comes from a per-lane register)
//   OPD+Lm+1   fp_add issue
//   OPD+Lm+G   chain value (G = La + 1); on the last step it is written to S /
//              T / D / the result tile buffer
module cov_engine #(
  parameter integer LANES       = 36,
  parameter integer MAX_N       = 64,
  parameter integer MAX_STATE   = 613,
  parameter integer OUT_WORDS   = 4,
  parameter integer IN_WORDS    = 1,      // 64-bit words per input beat: 1, 2 or 4
  parameter integer OFIFO_WORDS = 512     // result buffer size in words (see OB_TILES)
) (
  input  wire                    clk,
  input  wire                    rst,

  input  wire [11:0]             s_axil_awaddr,
  input  wire [2:0]              s_axil_awprot,
  input  wire                    s_axil_awvalid,
  output wire                    s_axil_awready,
  input  wire [31:0]             s_axil_wdata,
  input  wire [3:0]              s_axil_wstrb,
  input  wire                    s_axil_wvalid,
  output wire                    s_axil_wready,
  output wire [1:0]              s_axil_bresp,
  output wire                    s_axil_bvalid,
  input  wire                    s_axil_bready,
  input  wire [11:0]             s_axil_araddr,
  input  wire [2:0]              s_axil_arprot,
  input  wire                    s_axil_arvalid,
  output wire                    s_axil_arready,
  output wire [31:0]             s_axil_rdata,
  output wire [1:0]              s_axil_rresp,
  output wire                    s_axil_rvalid,
  input  wire                    s_axil_rready,

  input  wire [IN_WORDS*64-1:0]  s_axis_tdata,
  input  wire [IN_WORDS*8-1:0]   s_axis_tkeep,
  input  wire                    s_axis_tvalid,
  output wire                    s_axis_tready,
  input  wire                    s_axis_tlast,

  output wire [OUT_WORDS*64-1:0] m_axis_tdata,
  output wire [OUT_WORDS*8-1:0]  m_axis_tkeep,
  output wire                    m_axis_tvalid,
  input  wire                    m_axis_tready,
  output wire                    m_axis_tlast,

  output wire                    irq,
  output wire                    busy
);

  `include "fp_latency.vh"

  // ---------------------------------------------------------------------------
  // elaboration-time checks
  // ---------------------------------------------------------------------------
  generate
    if ((LANES != 1) && (LANES != 2) && (LANES != 3) && (LANES != 6) &&
        (LANES != 12) && (LANES != 18) && (LANES != 36)) begin : g_bad_lanes
      $error("cov_engine: LANES must be 1, 2, 3, 6, 12, 18 or 36");
    end
    if ((OUT_WORDS != 1) && (OUT_WORDS != 2) && (OUT_WORDS != 4) && (OUT_WORDS != 8))
      begin : g_bad_out_words
      $error("cov_engine: OUT_WORDS must be 1, 2, 4 or 8");
    end
    if ((IN_WORDS != 1) && (IN_WORDS != 2) && (IN_WORDS != 4)) begin : g_bad_in_words
      $error("cov_engine: IN_WORDS must be 1, 2 or 4");
    end
    if ((MAX_N < 1) || (MAX_N > 65535)) begin : g_bad_max_n
      $error("cov_engine: MAX_N must be in 1 .. 65535");
    end
    if ((MAX_STATE < 13) || (MAX_STATE > 65535)) begin : g_bad_max_state
      $error("cov_engine: MAX_STATE must be in 13 .. 65535");
    end
    if ((FP_MUL_LATENCY < 1) || (FP_ADD_LATENCY < 1) || (FP_ADD_LATENCY > 16))
      begin : g_bad_lat
      $error("cov_engine: FP_MUL_LATENCY >= 1 and FP_ADD_LATENCY in 1 .. 16 required");
    end
    if (OFIFO_WORDS < LANES) begin : g_bad_ofifo
      $error("cov_engine: OFIFO_WORDS must be at least LANES");
    end
  endgenerate

  // ---------------------------------------------------------------------------
  // geometry
  // ---------------------------------------------------------------------------
  localparam integer R    = (LANES <= 6) ? LANES : 6;        // lane rows
  localparam integer C    = (LANES <= 6) ? 1 : LANES / 6;    // lane columns
  localparam integer LM   = FP_MUL_LATENCY;
  localparam integer LA   = FP_ADD_LATENCY;
  localparam integer OPD  = 4;              // op (stage 0) to multiplier issue
  localparam integer G    = LA + 1;          // interleave: adder input register + fp_add
  localparam integer PD   = OPD + LM + G;    // op to chain value
  localparam integer DRS  = OPD + LM - 4;    // stage that computes the D_k read address
  localparam integer KW   = $clog2(MAX_N + 1);
  localparam integer CTW  = $clog2(MAX_STATE + 1) + 1;
  // result tile buffer: OFIFO_WORDS / LANES tiles (at least 4 groups), power of two
  localparam integer OB_MIN   = (OFIFO_WORDS + LANES - 1) / LANES;
  // the output is held until the input ended cleanly (rtl/README.md, Input stream):
  // the buffer keeps what the L phase computes meanwhile, at least 512 tiles (one
  // block RAM deep in either family)
  localparam integer OB_NEED0 = (OB_MIN > 4 * G) ? OB_MIN : 4 * G;
  localparam integer OB_NEED  = (OB_NEED0 > 512) ? OB_NEED0 : 512;
  localparam integer OB_TILES = 1 << $clog2(OB_NEED);
  localparam integer FW   = $clog2(OB_TILES) + 1;
  localparam integer OCW  = $clog2(OUT_WORDS + 1);

  localparam integer SW   = (13 + C - 1) / C;          // S_k words per row per bank
  localparam integer TW   = (3 + C - 1) / C;
  localparam integer DW   = 6 / C;

  localparam integer DV_D = 13 * MAX_N;
  localparam integer DD_D = 3 * MAX_N;
  localparam integer S_D  = SW * MAX_N;
  localparam integer T_D  = TW * MAX_N;
  localparam integer D_D  = DW * MAX_N;
  localparam integer PV_PW = $clog2(13 * MAX_STATE + 1);   // Pv stream offsets
  localparam integer DV_A = $clog2(DV_D);
  localparam integer DD_A = $clog2(DD_D);
  localparam integer S_A  = (S_D > 1) ? $clog2(S_D) : 1;
  localparam integer T_A  = (T_D > 1) ? $clog2(T_D) : 1;
  localparam integer D_A  = (D_D > 1) ? $clog2(D_D) : 1;
  // width of the scheduler's address bases: the widest kept-result / dv / dd address
  localparam integer BW_1 = (DV_A > DD_A) ? DV_A : DD_A;
  localparam integer BW_2 = (S_A > T_A) ? S_A : T_A;
  localparam integer BW_3 = (BW_1 > BW_2) ? BW_1 : BW_2;
  localparam integer BW   = (BW_3 > D_A) ? BW_3 : D_A;
  localparam [3:0]      C4    = C[3:0];

  localparam [1:0] PH_L = 2'd0, PH_T = 2'd1, PH_D = 2'd2, PH_F = 2'd3;

  localparam [7:0] E_OK = 8'd0, E_N_ZERO = 8'd1, E_N_RANGE = 8'd2, E_STATE = 8'd3,
                   E_SHORT = 8'd4, E_LONG = 8'd5, E_BUSY = 8'd6, E_COLS = 8'd7,
                   E_COLS_NZ = 8'd8;

  localparam [1:0] S_IDLE = 2'd0, S_INPUT = 2'd1, S_DISCARD = 2'd2, S_RUN = 2'd3;

  // ---------------------------------------------------------------------------
  // register file
  // ---------------------------------------------------------------------------
  wire [15:0] cfg_n, cfg_state;
  wire        cfg_pf;
  wire [12:0] cfg_dv_cols;
  wire        cfg_dv_pack;
  wire        ctrl_start, ctrl_soft_reset, ctrl_clear;

  reg  [1:0]  state_q;
  reg         busy_q, done_q;
  reg  [7:0]  err_q;
  reg  [63:0] cycles_q, compute_q, muls_q;
  reg  [31:0] in_count_q;
  reg  [3:0]  phase_st;
  wire [31:0] sent;

  // EXPECT_IN / EXPECT_OUT for the register file only (the datapath counts its
  // input by position and its output by tiles): four register stages behind the
  // configuration registers, at most one product or two additions per stage; the
  // products are 16 x 16 (n N, n (n - 1)) and 16 x 7 bits, one MULT18X18D each.
  //   EXPECT_IN  = 13 N + (9 shared) + n (D + 18 + (9 per feature)), D = 78 dv words
  //                per record, or 6 K when the stream is packed (DV_COLS bit 15)
  //   EXPECT_OUT = n (6 N) + 18 n (n - 1) + 21 n
  // cfg_dvw_q (D, one cycle behind DV_COLS) is also what START latches for the input
  // side (the START that uses it is writes later)
  reg  [6:0]  cfg_dvw_q;                                               // stage 1
  reg  [15:0] ex_n_q, ex_nm1_q, ex_s_q;                                // stage 1
  reg  [31:0] ex_13s_q;                                                // stage 1
  reg  [31:0] ex_ns_q, ex_nn_q, ex_21n_q, ex_13p_q;                    // stage 2
  reg  [15:0] ex_n2_q;                                                 // stage 2
  reg  [6:0]  ex_rec_q;                                                // stage 2
  reg  [31:0] ex_nns3_q, ex_nn18_q, ex_21n3_q, ex_in3_q, ex_13p3_q;    // stage 3
  reg  [31:0] expect_in, expect_out;                                   // stage 4
  wire [31:0] cfg_s32 = {16'd0, cfg_state};
  integer pc;
  reg  [3:0]  pop_c;
  always @* begin
    pop_c = 4'd0;
    for (pc = 0; pc < 13; pc = pc + 1) pop_c = pop_c + {3'd0, cfg_dv_cols[pc]};
  end
  always @(posedge clk) begin
    cfg_dvw_q <= cfg_dv_pack ? {1'b0, pop_c, 2'b00} + {2'b00, pop_c, 1'b0} : 7'd78;
    ex_n_q    <= cfg_n;
    ex_nm1_q  <= cfg_n - 16'd1;        // (n = 0 is refused by START)
    ex_s_q    <= cfg_state;
    ex_13s_q  <= {cfg_s32[28:0], 3'b000} + {cfg_s32[29:0], 2'b00} + cfg_s32;
    ex_ns_q   <= {16'd0, ex_n_q} * {16'd0, ex_s_q};                   // n N
    ex_nn_q   <= {16'd0, ex_n_q} * {16'd0, ex_nm1_q};                 // n (n - 1)
    ex_21n_q  <= {12'd0, ex_n_q, 4'd0} + {14'd0, ex_n_q, 2'b00} + {16'd0, ex_n_q};
    ex_n2_q   <= ex_n_q;
    ex_rec_q  <= cfg_dvw_q + 7'd18 + (cfg_pf ? 7'd9 : 7'd0);          // words per record
    ex_13p_q  <= ex_13s_q + (cfg_pf ? 32'd0 : 32'd9);                 // 13 N + shared Padd
    ex_nns3_q <= {ex_ns_q[29:0], 2'b00} + {ex_ns_q[30:0], 1'b0};      // 6 n N
    ex_nn18_q <= {ex_nn_q[27:0], 4'd0} + {ex_nn_q[30:0], 1'b0};
    ex_21n3_q <= ex_21n_q;
    ex_in3_q  <= {16'd0, ex_n2_q} * {25'd0, ex_rec_q};                // n records
    ex_13p3_q <= ex_13p_q;
    expect_in  <= ex_13p3_q + ex_in3_q;
    expect_out <= ex_nns3_q + ex_nn18_q + ex_21n3_q;
  end

  cov_engine_regs #(
    .ADDR_W(12), .LANES(LANES), .MAX_N(MAX_N), .MAX_STATE(MAX_STATE),
    .OUT_WORDS(OUT_WORDS), .IN_WORDS(IN_WORDS), .LANE_ROWS(R), .LANE_COLS(C),
    .FP_MUL_LAT(LM), .FP_ADD_LAT(LA), .INTERLEAVE(G), .OP_DEPTH(OPD)
  ) u_regs (
    .clk (clk), .rst (rst),
    .s_axil_awaddr (s_axil_awaddr), .s_axil_awprot (s_axil_awprot),
    .s_axil_awvalid (s_axil_awvalid), .s_axil_awready (s_axil_awready),
    .s_axil_wdata (s_axil_wdata), .s_axil_wstrb (s_axil_wstrb),
    .s_axil_wvalid (s_axil_wvalid), .s_axil_wready (s_axil_wready),
    .s_axil_bresp (s_axil_bresp), .s_axil_bvalid (s_axil_bvalid),
    .s_axil_bready (s_axil_bready),
    .s_axil_araddr (s_axil_araddr), .s_axil_arprot (s_axil_arprot),
    .s_axil_arvalid (s_axil_arvalid), .s_axil_arready (s_axil_arready),
    .s_axil_rdata (s_axil_rdata), .s_axil_rresp (s_axil_rresp),
    .s_axil_rvalid (s_axil_rvalid), .s_axil_rready (s_axil_rready),
    .cfg_n_o (cfg_n), .cfg_state_o (cfg_state), .cfg_padd_mode_o (cfg_pf),
    .cfg_dv_cols_o (cfg_dv_cols), .cfg_dv_pack_o (cfg_dv_pack),
    .ctrl_start_o (ctrl_start), .ctrl_soft_reset_o (ctrl_soft_reset),
    .ctrl_clear_o (ctrl_clear),
    .st_busy_i (busy_q), .st_done_i (done_q), .st_err_i (err_q), .st_phase_i (phase_st),
    .st_cycles_i (cycles_q), .st_compute_i (compute_q), .st_muls_i (muls_q),
    .st_in_count_i (in_count_q), .st_out_count_i (sent),
    .st_expect_in_i (expect_in), .st_expect_out_i (expect_out)
  );

  wire core_rst = rst || ctrl_soft_reset;

  // ---------------------------------------------------------------------------
  // job control
  // ---------------------------------------------------------------------------
  reg  [KW-1:0] n_q;
  reg  [KW-1:0] nlast_q;      // n - 1, for the scheduler's last-feature compare
  reg  [15:0]   nst_q;
  reg           pf_q;
  reg           comp_q;
  reg           comp_inc_q;   // COMPUTE counts this cycle (comp_q || grp_start, registered)
  reg  [12:0]   dv_cols_q;    // dv columns that take part in the L and F chains
  reg           pack_q;       // the stream carries only those columns (packed dv_k)
  reg  [6:0]    dvw_q;        // dv words per record: 78, or 6 K packed
  reg  [3:0]    kcols_q;      // their number K
  reg  [55:0]   col_list_q;   // entry s at [4s +: 4]: the s-th column of DV_COLS
  reg  [55:0]   col_div_q;    // entry s: col_list[s] / C
  reg  [55:0]   col_mod_q;    // entry s: col_list[s] % C
  reg  [3:0]    cl_idx_q;     // column list builder: next column to look at
  reg  [3:0]    cl_div_q, cl_mod_q;   // cl_idx / C, cl_idx % C
  reg           cols_nz_q;    // a word of a skipped dv column was not +-0.0
  wire [7:0] cfg_err_c = (cfg_n == 16'd0)                    ? E_N_ZERO :
                         (cfg_n > MAX_N[15:0])               ? E_N_RANGE :
                         ((cfg_state < 16'd13) ||
                          (cfg_state > MAX_STATE[15:0]))      ? E_STATE :
                         (cfg_dv_cols == 13'd0)              ? E_COLS : E_OK;
  // registered: a START write comes at least two cycles after the last
  // configuration write (AXI4-Lite: one write at a time, B answered in between),
  // and the range compares stay out of the job_start fan-out
  reg [7:0] cfg_err;
  always @(posedge clk) cfg_err <= cfg_err_c;
  wire job_start = ctrl_start && (state_q == S_IDLE) && (cfg_err == E_OK);

  wire out_last;         // the beat with tlast is handed over
  wire sched_done;
  wire grp_start;

  // the input side (cov_engine_in) hands over one registered beat a cycle
  wire       bt_in, bt_in_last, bt_in_complete, bt_in_extra;
  wire       in_nz;        // registered: the previous beat held a non-zero skipped-column word
  wire [2:0] bt_in_words;
  wire       in_wr = bt_in && (state_q == S_INPUT);
  // input errors end the job at once; the L groups already computing are dropped
  // (scheduler, op pipeline and result path flushed), nothing was sent
  wire in_err_short = in_wr && bt_in_last && !bt_in_complete;
  wire in_err_long  = in_wr && !in_err_short && (bt_in_extra || (bt_in_complete && !bt_in_last));
  // (the beat that completes the input holds no dv word: every stream ends with a
  // dd / Padd_k section of 9 or more words, or with Pv, i.e. three beats or more after
  // the last dv word, so a skipped-column word is in cols_nz_q by then (in_nz comes
  // a cycle after its beat) and the per-word check stays out of the abort fan-out)
  wire in_err_nz    = in_wr && !in_err_short && !in_err_long && bt_in_complete && cols_nz_q;
  wire in_ok        = in_wr && !in_err_short && !in_err_long && !in_err_nz && bt_in_complete;
  wire in_abort     = in_err_short || in_err_long || in_err_nz;

  assign irq  = done_q;
  assign busy = busy_q;

  always @(posedge clk) begin
    if (core_rst) begin
      state_q    <= S_IDLE;
      busy_q     <= 1'b0;
      done_q     <= 1'b0;
      err_q      <= E_OK;
      cycles_q   <= 64'd0;
      compute_q  <= 64'd0;
      in_count_q <= 32'd0;
      comp_q     <= 1'b0;
      comp_inc_q <= 1'b0;
      n_q        <= {KW{1'b0}};
      nlast_q    <= {KW{1'b0}};
      nst_q      <= 16'd13;
      pf_q       <= 1'b0;
      dv_cols_q  <= 13'h1FFF;
      pack_q     <= 1'b0;
      dvw_q      <= 7'd78;
      cols_nz_q  <= 1'b0;
    end else begin
      if (busy_q) cycles_q <= cycles_q + 64'd1;
      // COMPUTE runs from the first group start (possibly during the input); counted
      // a cycle late (comp_inc_q) so the scheduler's group start stays out of the
      // 64-bit adder: the count is complete a cycle after comp_q falls, long before
      // DONE (the last result beat is many cycles after the scheduler's end)
      comp_inc_q <= comp_q || grp_start;
      if (comp_inc_q) compute_q <= compute_q + 64'd1;
      if (grp_start) comp_q <= 1'b1;
      if (ctrl_clear && !ctrl_start) begin
        done_q <= 1'b0;
        err_q  <= E_OK;
      end
      if (ctrl_start) begin
        if (state_q != S_IDLE) begin
          if (err_q == E_OK) err_q <= E_BUSY;
        end else begin
          cycles_q   <= 64'd0;
          compute_q  <= 64'd0;
          in_count_q <= 32'd0;
          err_q      <= cfg_err;
          done_q     <= (cfg_err != E_OK);
          if (cfg_err == E_OK) begin
            busy_q    <= 1'b1;
            state_q   <= S_INPUT;
            n_q       <= cfg_n[KW-1:0];
            nlast_q   <= cfg_n[KW-1:0] - {{(KW - 1){1'b0}}, 1'b1};
            nst_q     <= cfg_state;
            pf_q      <= cfg_pf;
            dv_cols_q <= cfg_dv_cols;
            pack_q    <= cfg_dv_pack;
            dvw_q     <= cfg_dvw_q;
            cols_nz_q <= 1'b0;
          end
        end
      end
      if (bt_in && ((state_q == S_INPUT) || (state_q == S_DISCARD)))
        in_count_q <= in_count_q + {29'd0, bt_in_words};
      case (state_q)
        S_INPUT: begin
          if (in_nz) cols_nz_q <= 1'b1;
          if (in_abort) comp_q <= 1'b0;
          if (in_err_short || in_err_nz || (in_err_long && bt_in_last)) begin
            err_q   <= in_err_short ? E_SHORT : in_err_nz ? E_COLS_NZ : E_LONG;
            done_q  <= 1'b1;
            busy_q  <= 1'b0;
            state_q <= S_IDLE;
          end else if (in_err_long) begin
            err_q   <= E_LONG;
            state_q <= S_DISCARD;
          end else if (in_ok) begin
            state_q <= S_RUN;
          end
        end
        S_DISCARD: if (bt_in && bt_in_last) begin
          done_q  <= 1'b1;
          busy_q  <= 1'b0;
          state_q <= S_IDLE;
        end
        S_RUN: begin
          if (sched_done) comp_q <= 1'b0;
          if (out_last) begin
            done_q  <= 1'b1;
            busy_q  <= 1'b0;
            state_q <= S_IDLE;
          end
        end
        default: ;
      endcase
    end
  end

  // the K columns of DV_COLS in increasing order, one column a cycle over the 13
  // cycles after START (compute starts hundreds of cycles later, after the input),
  // with the step offsets the operand addresses need: column / C and column % C
  // (S_k bank word and word select), counted along (the Pv row offset is the
  // column itself: Pv is column-major in its buffer)
  always @(posedge clk) begin
    if (core_rst) begin
      kcols_q    <= 4'd13;
      cl_idx_q   <= 4'd13;
    end else if (job_start) begin
      kcols_q    <= 4'd0;
      cl_idx_q   <= 4'd0;
      cl_div_q   <= 4'd0;
      cl_mod_q   <= 4'd0;
    end else if (cl_idx_q != 4'd13) begin
      cl_idx_q <= cl_idx_q + 4'd1;
      if (cl_mod_q == C4 - 4'd1) begin
        cl_mod_q <= 4'd0;
        cl_div_q <= cl_div_q + 4'd1;
      end else begin
        cl_mod_q <= cl_mod_q + 4'd1;
      end
      if (dv_cols_q[cl_idx_q]) begin
        col_list_q[kcols_q*4 +: 4]       <= cl_idx_q;
        col_div_q[kcols_q*4 +: 4]        <= cl_div_q;
        col_mod_q[kcols_q*4 +: 4]        <= cl_mod_q;
        kcols_q <= kcols_q + 4'd1;
      end
    end
  end

  // ---------------------------------------------------------------------------
  // scheduler
  // ---------------------------------------------------------------------------
  reg  [FW-1:0]  ofree;       // result tile slots free (reserved at group start,
                              // freed when read out)
  wire           ob_rd;
  wire [FW-1:0]  grp_words;
  wire           op_valid, op_first, op_last, op_byp, op_diag;
  wire [1:0]     op_phase, sched_phase;
  wire [3:0]     op_step;
  wire [BW-1:0]  op_rb1, op_rb2, op_wa;
  wire           op_keep;
  // (only the column tile's low bits route operands; the Pv address uses op_pvb)
  /* verilator lint_off UNUSEDSIGNAL */
  wire [CTW-1:0] op_ct;
  /* verilator lint_on UNUSEDSIGNAL */
  wire [PV_PW-1:0] op_pvb;
  wire [2:0]     op_rt;
  wire [LANES-1:0] op_mask;
  wire           op_jlast;

  // (the scheduler and the input side restart at job_start and read n_q /
  // nlast_q / nst_q from the next cycle on, when they hold the job's values)

  // Group start gate. After the input: every group. During the input (overlap):
  // L groups whose last tile (feature nk, columns < ncole) has its data in, i.e.
  // feature record nk and, for feature 0, the Pv columns (rtl/README.md).
  wire [1:0]    nxt_phase;
  wire [KW-1:0] nxt_k;
  wire [15:0]   nxt_cole;
  wire [KW:0]   wm_feat;
  wire [15:0]   wm_pv_cols;
  wire          wm_pv_done;
  wire wm_ok = ({1'b0, nxt_k} < wm_feat) &&
               ((nxt_k != {KW{1'b0}}) || wm_pv_done || (wm_pv_cols >= nxt_cole));
  wire sched_go = (state_q == S_RUN) ||
                  ((state_q == S_INPUT) && (nxt_phase == PH_L) && wm_ok);
  // Drop everything computed for the job: on a core reset, and the cycle after an
  // input error (registered: the flush fans out to the scheduler, the op pipeline
  // and the result path). In that cycle nothing can start (sched_go needs S_INPUT /
  // S_RUN, which the error left), and the MULS count is masked, so the extra cycle
  // is not visible.
  reg  abort_q;
  always @(posedge clk) abort_q <= in_abort && !core_rst;
  wire flush = core_rst || abort_q;

  cov_engine_sched #(
    .ROWS(R), .COLS(C), .G(G), .OPD(OPD),
    .KW(KW), .CTW(CTW), .FW(FW), .SW(SW), .TW(TW), .DW(DW), .BW(BW), .PW(PV_PW)
  ) u_sched (
    // (a START in the flush cycle starts it; a core reset with a START leaves it
    // running into the first group's gate, which S_IDLE keeps shut, until the next START)
    .clk (clk), .rst (flush),
    .start_i (job_start), .nlast_i (nlast_q), .state_i (nst_q), .kcols_i (kcols_q),
    .go_i (sched_go),
    .nxt_phase_o (nxt_phase), .nxt_k_o (nxt_k), .nxt_cole_o (nxt_cole),
    .ofree_i (ofree),
    .grp_start_o (grp_start), .grp_words_o (grp_words),
    .op_valid_o (op_valid), .op_phase_o (op_phase), .op_step_o (op_step),
    .op_first_o (op_first), .op_last_o (op_last), .op_byp_o (op_byp),
    .op_diag_o (op_diag), .op_rb1_o (op_rb1), .op_rb2_o (op_rb2), .op_wa_o (op_wa),
    .op_keep_o (op_keep), .op_ct_o (op_ct), .op_pvb_o (op_pvb),
    .op_rt_o (op_rt), .op_mask_o (op_mask), .op_jlast_o (op_jlast),
    .phase_o (sched_phase), .done_o (sched_done)
  );


  always @(posedge clk) begin
    if (flush || job_start) ofree <= OB_TILES[FW-1:0];
    else ofree <= ofree - (grp_start ? grp_words : {FW{1'b0}})
                        + {{(FW - 1){1'b0}}, ob_rd};
  end

  // ---------------------------------------------------------------------------
  // op pipeline (stages 1 .. PD)
  // ---------------------------------------------------------------------------
  // Each field is a shift register, stage st (1 .. PD) at [(st-1)*width +: width].
  reg [PD-1:0]       p_valid_sr;
  reg [PD*2-1:0]     p_phase_sr;
  reg [PD-1:0]       p_last_sr, p_diag_sr, p_jlast_sr;
  reg [PD*BW-1:0]    p_wa_sr;
  reg [PD-1:0]       p_keep_sr;
  reg [(OPD-1)*3-1:0] p_ct_sr;      // the column tile's low bits, to the routing stage
  reg [PD*3-1:0]     p_rt_sr;
  reg [PD*LANES-1:0] p_mask_sr;
  reg [OPD-1:0]      p_first_sr, p_byp_sr;
  reg [(OPD-1)*4-1:0] p_word_sr;
  always @(posedge clk) begin
    if (flush) p_valid_sr <= {PD{1'b0}};
    else          p_valid_sr <= {p_valid_sr[PD-2:0], op_valid};
    p_phase_sr <= {p_phase_sr[(PD-1)*2-1:0], op_phase};
    p_last_sr  <= {p_last_sr[PD-2:0], op_last};
    p_byp_sr   <= {p_byp_sr[OPD-2:0], op_byp};
    p_first_sr <= {p_first_sr[OPD-2:0], op_first};
    p_word_sr  <= {p_word_sr[(OPD-2)*4-1:0], op_word};
    p_diag_sr  <= {p_diag_sr[PD-2:0], op_diag};
    p_jlast_sr <= {p_jlast_sr[PD-2:0], op_jlast};
    p_wa_sr    <= {p_wa_sr[(PD-1)*BW-1:0], op_wa};
    p_keep_sr  <= {p_keep_sr[PD-2:0], op_keep};
    p_ct_sr    <= {p_ct_sr[(OPD-2)*3-1:0], op_ct[2:0]};
    p_rt_sr    <= {p_rt_sr[(PD-1)*3-1:0], op_rt};
    p_mask_sr  <= {p_mask_sr[(PD-1)*LANES-1:0], op_mask};
  end
  // the stages used: ..3 = operand routing (OPD - 1), ..is = issue (OPD),
  // ..bp = the stage before the adder input (OPD + LM - 1), ..pd = result (PD)
  wire             p_validis = p_valid_sr[OPD-1];
  wire             p_firstis = p_first_sr[OPD-1];
  wire             p_bypis   = p_byp_sr[OPD-1];
  wire [LANES-1:0] p_maskis  = p_mask_sr[(OPD-1)*LANES +: LANES];
  wire [1:0]       p_phase3  = p_phase_sr[(OPD-2)*2 +: 2];
  wire [2:0]       p_rt3     = p_rt_sr[(OPD-2)*3 +: 3];
  wire [2:0]       p_ct3     = p_ct_sr[(OPD-2)*3 +: 3];
  wire [3:0]       p_word3   = p_word_sr[(OPD-2)*4 +: 4];
  wire             p_diagbp  = p_diag_sr[OPD+LM-2];
  wire [2:0]       p_rtbp    = p_rt_sr[(OPD+LM-2)*3 +: 3];
  /* verilator lint_off UNUSEDSIGNAL */
  wire [BW-1:0]    p_wadr    = p_wa_sr[(DRS-1)*BW +: BW];   // (BW: the widest buffer)
  /* verilator lint_on UNUSEDSIGNAL */
  wire             p_validpd = p_valid_sr[PD-1];
  wire [1:0]       p_phasepd = p_phase_sr[(PD-1)*2 +: 2];
  wire             p_lastpd  = p_last_sr[PD-1];
  wire             p_jlastpd = p_jlast_sr[PD-1];
  /* verilator lint_off UNUSEDSIGNAL */
  wire [BW-1:0]    p_wapd    = p_wa_sr[(PD-1)*BW +: BW];
  /* verilator lint_on UNUSEDSIGNAL */
  wire             p_keeppd  = p_keep_sr[PD-1];
  wire [2:0]       p_rtpd    = p_rt_sr[(PD-1)*3 +: 3];
  wire [LANES-1:0] p_maskpd  = p_mask_sr[(PD-1)*LANES +: LANES];

  // MULS: the lanes of every issued op that is not a bypass step, counted by a
  // pipelined popcount (per lane column, then the columns, then the sum)
  reg [C*3-1:0] mc_col_q, mc_col_d;
  reg [5:0]     mc_sum_q, mc_tmp;
  reg [2:0]     mc_c;
  integer mr, mcc;
  always @* begin
    mc_tmp = 6'd0;
    for (mcc = 0; mcc < C; mcc = mcc + 1) mc_tmp = mc_tmp + {3'd0, mc_col_q[mcc*3 +: 3]};
    for (mcc = 0; mcc < C; mcc = mcc + 1) begin
      mc_c = 3'd0;
      for (mr = 0; mr < R; mr = mr + 1)
        mc_c = mc_c + {2'd0, p_validis && !p_bypis && !abort_q && p_maskis[mcc*R + mr]};
      mc_col_d[mcc*3 +: 3] = mc_c;
    end
  end
  always @(posedge clk) begin
    mc_col_q <= mc_col_d;
    mc_sum_q <= mc_tmp;
    if (core_rst || job_start) muls_q <= 64'd0;
    else muls_q <= muls_q + {58'd0, mc_sum_q};
  end
  // (the two stages are empty at the next START: a job ends with its output)

  // ---------------------------------------------------------------------------
  // operand buffers
  // ---------------------------------------------------------------------------
  // Address arithmetic is done in 32 bits and sliced to the RAM address width.
  // The operand read addresses are a tile base from the scheduler (feature
  // multiples it counts) plus a step offset from the per-job column tables:
  // one adder each, no multiplier or divider in the op path.
  /* verilator lint_off UNUSEDSIGNAL */
  // L and F chains run over the DV_COLS columns only (step s -> column col_list[s]);
  // T and D chains over s = 0..2 (offsets s / C and s % C are constants)
  localparam integer T1D = 1 / C, T2D = 2 / C, T1M = 1 % C, T2M = 2 % C;
  localparam [3:0] T1_DIV = T1D[3:0], T2_DIV = T2D[3:0], T1_MOD = T1M[3:0], T2_MOD = T2M[3:0];
  wire        op_lf     = (op_phase == PH_L) || (op_phase == PH_F);
  wire [3:0]  s_col     = col_list_q[op_step*4 +: 4];
  wire [3:0]  s_cdiv    = col_div_q[op_step*4 +: 4];
  wire [3:0]  s_cmod    = col_mod_q[op_step*4 +: 4];
  wire [3:0]  t_div     = (op_step == 4'd0) ? 4'd0 : (op_step == 4'd1) ? T1_DIV : T2_DIV;
  wire [3:0]  t_mod     = (op_step == 4'd0) ? 4'd0 : (op_step == 4'd1) ? T1_MOD : T2_MOD;
  wire [3:0]  op_word   = op_lf ? s_cmod : t_mod;     // word of an S / T row bank
  wire [31:0] rb1_32    = {{(32 - BW){1'b0}}, op_rb1};
  wire [31:0] rb2_32    = {{(32 - BW){1'b0}}, op_rb2};
  wire [31:0] step32    = {28'd0, op_step};
  // stage-0 read addresses
  // Pv, column-major in its buffer: row j of column c at stream offset 13c + j;
  // an L step reads row col_list[s] of the tile's columns, p0 = 13 C ct + col_list[s]
  // (the tile base 13 C ct is counted by the scheduler; cov_engine_in banks it)
  wire [31:0] pv_p032 = {{(32 - PV_PW){1'b0}}, op_pvb} + {28'd0, s_col};
  // dv_k is kept as streamed: column j at 13k + j, or (packed) the s-th DV_COLS column
  // at 13k + s
  wire [31:0] dv_ra32 = rb1_32 + (pack_q ? step32 : {28'd0, s_col});
  wire [31:0] dd_ra32 = rb1_32 + step32;
  wire [31:0] pa_ra32 = (pf_q ? rb1_32 : 32'd0) + step32;
  wire [31:0] s_ra32  = rb2_32 + {28'd0, s_cdiv};
  wire [31:0] t_ra32  = rb2_32 + {28'd0, t_div};
  /* verilator lint_on UNUSEDSIGNAL */

  // read addresses, registered (stage 1 reads the RAMs). D_k: the address (the
  // tile's wa) is registered at stage DRS, RAM read at DRS + 1, output register
  // at DRS + 2, per-lane bypass register at DRS + 3 = OPD + LM - 1, loaded into
  // the adder input register at OPD + LM with the products.
  reg  [DV_A-1:0] dv_ra;
  reg  [DD_A-1:0] dd_ra, pa_ra;
  reg  [S_A-1:0]  s_ra;
  reg  [T_A-1:0]  t_ra;
  reg  [D_A-1:0]  d_ra;
  always @(posedge clk) begin
    dv_ra <= dv_ra32[DV_A-1:0];
    dd_ra <= dd_ra32[DD_A-1:0];
    pa_ra <= pa_ra32[DD_A-1:0];
    s_ra  <= s_ra32[S_A-1:0];
    t_ra  <= t_ra32[T_A-1:0];
    d_ra  <= p_wadr[D_A-1:0];
  end
  // result write addresses (stage PD): the tile's wa
  wire [S_A-1:0]  s_wa  = p_wapd[S_A-1:0];
  wire [T_A-1:0]  t_wa  = p_wapd[T_A-1:0];
  wire [D_A-1:0]  d_wa  = p_wapd[D_A-1:0];
  wire s_keep = p_keeppd;

  wire res_last = p_validpd && p_lastpd;
  wire [LANES*64-1:0] res;

  wire [C*64-1:0] pv_rd;
  wire [6*64-1:0] dv_rd, dd_rd;
  wire [3*64-1:0] pa_rd;
  wire [6*C*64-1:0] s_rd, t_rd, d_rd;

  cov_engine_in #(
    .IN_WORDS(IN_WORDS), .COLS(C), .MAX_N(MAX_N), .MAX_STATE(MAX_STATE), .KW(KW),
    .DV_A(DV_A), .DD_A(DD_A), .PV_PW(PV_PW)
  ) u_in (
    .clk (clk), .rst (core_rst), .start_i (job_start),
    .n_i (n_q), .state_i (nst_q), .pf_i (job_start ? cfg_pf : pf_q),
    .dv_cols_i (dv_cols_q), .packed_i (job_start ? cfg_dv_pack : pack_q),
    .dv_words_i (job_start ? cfg_dvw_q : dvw_q),
    .s_axis_tdata (s_axis_tdata), .s_axis_tkeep (s_axis_tkeep),
    .s_axis_tvalid (s_axis_tvalid), .s_axis_tready (s_axis_tready),
    .s_axis_tlast (s_axis_tlast),
    .beat_o (bt_in), .beat_last_o (bt_in_last), .beat_words_o (bt_in_words),
    .beat_complete_o (bt_in_complete), .beat_extra_o (bt_in_extra),
    .write_i (state_q == S_INPUT), .nz_o (in_nz),
    .feat_o (wm_feat), .pv_cols_o (wm_pv_cols), .pv_done_o (wm_pv_done),
    .dv_ra_i (dv_ra), .dd_ra_i (dd_ra), .pa_row_i (pa_ra), .pv_p0_i (pv_p032[PV_PW-1:0]),
    .dv_rd_o (dv_rd), .dd_rd_o (dd_rd), .pa_rd_o (pa_rd), .pv_rd_o (pv_rd)
  );

  // Kept-result read enables: a RAM's read register and output register advance only
  // while an op that reads it is at stage 1 (RAM read) or 2 (output register), so
  // the S / T / D banks hold between their uses (no switching on silicon, no
  // evaluation in Verilator). S is read by F ops, T by D ops (both routed at
  // stage 3), D by diagonal tiles (read at DRS + 1, output register at DRS + 2).
  wire s_re = (p_valid_sr[0] && (p_phase_sr[1:0] == PH_F)) ||
              (p_valid_sr[1] && (p_phase_sr[3:2] == PH_F));
  wire t_re = (p_valid_sr[0] && (p_phase_sr[1:0] == PH_D)) ||
              (p_valid_sr[1] && (p_phase_sr[3:2] == PH_D));
  wire d_re = (p_valid_sr[DRS] && p_diag_sr[DRS]) ||
              (p_valid_sr[DRS+1] && p_diag_sr[DRS+1]);

  genvar b, w;
  generate
    for (b = 0; b < 6; b = b + 1) begin : g_row
      // kept results: bank b holds row b; row b is lane row b % R of tiles rt = b / R
      wire row_hit = ({29'd0, p_rtpd} == b / R);
      wire [C*64-1:0] row_res;
      for (w = 0; w < C; w = w + 1) begin : g_w
        assign row_res[w*64 +: 64] = res[(w*R + b % R)*64 +: 64];
      end
      cov_engine_ram #(.WIDTH(C*64), .DEPTH(S_D), .AW(S_A), .OUT_REG(1)) u_s (
        .clk (clk),
        .we_i (res_last && (p_phasepd == PH_L) && row_hit && s_keep),
        .waddr_i (s_wa), .wdata_i (row_res),
        .re_i (s_re), .raddr_i (s_ra), .rdata_o (s_rd[b*C*64 +: C*64])
      );
      cov_engine_ram #(.WIDTH(C*64), .DEPTH(T_D), .AW(T_A), .OUT_REG(1)) u_t (
        .clk (clk),
        .we_i (res_last && (p_phasepd == PH_T) && row_hit),
        .waddr_i (t_wa), .wdata_i (row_res),
        .re_i (t_re), .raddr_i (t_ra), .rdata_o (t_rd[b*C*64 +: C*64])
      );
      cov_engine_ram #(.WIDTH(C*64), .DEPTH(D_D), .AW(D_A), .OUT_REG(1)) u_d (
        .clk (clk),
        .we_i (res_last && (p_phasepd == PH_D) && row_hit),
        .waddr_i (d_wa), .wdata_i (row_res),
        .re_i (d_re), .raddr_i (d_ra), .rdata_o (d_rd[b*C*64 +: C*64])
      );
    end
  endgenerate

  // ---------------------------------------------------------------------------
  // operand routing (stage OPD - 1) into per-lane operand registers
  // ---------------------------------------------------------------------------
  // Row operand A[r] (lane row r) and column operand B[c] (lane column c). Bank
  // and word selects that are constant for a geometry (one row tile, one column
  // tile, one word per row bank) are elaboration constants.
  localparam integer RT_N = 6 / R;        // row tiles
  localparam integer CT_6 = 6 / C;        // column tiles of a 6-column block
  reg [R*64-1:0] a_mux;
  reg [C*64-1:0] b_mux;
  integer ri, ci;
  reg [3:0] bank, colx, wsel;
  always @* begin
    wsel = (C == 1) ? 4'd0 : p_word3;
    for (ri = 0; ri < R; ri = ri + 1) begin
      bank = (RT_N == 1) ? ri[3:0] : {1'b0, p_rt3} * R[3:0] + ri[3:0];
      case (p_phase3)
        PH_L:    a_mux[ri*64 +: 64] = dv_rd[bank*64 +: 64];
        PH_T:    a_mux[ri*64 +: 64] = dd_rd[bank*64 +: 64];
        PH_D:    a_mux[ri*64 +: 64] = t_rd[({28'd0, bank}*C + {28'd0, wsel})*64 +: 64];
        default: a_mux[ri*64 +: 64] = s_rd[({28'd0, bank}*C + {28'd0, wsel})*64 +: 64];
      endcase
    end
    for (ci = 0; ci < C; ci = ci + 1) begin
      colx = (CT_6 == 1) ? ci[3:0] : {1'b0, p_ct3[2:0]} * C[3:0] + ci[3:0];
      case (p_phase3)
        PH_L:    b_mux[ci*64 +: 64] = pv_rd[ci*64 +: 64];
        PH_T:    b_mux[ci*64 +: 64] = (colx < 3) ? pa_rd[colx*64 +: 64] : 64'd0;
        PH_D:    b_mux[ci*64 +: 64] = dd_rd[colx*64 +: 64];
        default: b_mux[ci*64 +: 64] = dv_rd[colx*64 +: 64];
      endcase
    end
  end

  // bypass data (stage OPD + LM - 1 -> per-lane register -> adder input):
  // D_k for diagonal F tiles, +0.0 for the other tiles of a (K+1)-step group
  reg [LANES*64-1:0] byp_mux;
  integer li;
  /* verilator lint_off UNUSEDSIGNAL */
  integer lrow;      // li % R, < 6
  /* verilator lint_on UNUSEDSIGNAL */
  reg [3:0] brow;
  always @* begin
    for (li = 0; li < LANES; li = li + 1) begin
      lrow = li % R;
      brow = (RT_N == 1) ? lrow[3:0] : {1'b0, p_rtbp} * R[3:0] + lrow[3:0];
      byp_mux[li*64 +: 64] = p_diagbp ? d_rd[({28'd0, brow}*C + li / R)*64 +: 64] : 64'd0;
    end
  end

  // per-lane registers: lane (r, c) = c*R + r gets A[r] and B[c] (each routing
  // output drives C or R registers, not C or R multipliers). The copies of one
  // operand hold the same value, so Yosys's opt_merge would fold them into one
  // register and then share the multipliers' identical first-stage logic (unpack,
  // leading-zero windows) across lanes: one cell driving lanes far apart on the
  // die (the LANES = 6 critical path of f061ffb, 9.4 ns, 8 ns of it routing).
  // keep on the process keeps each lane's register and the logic behind it its own.
  wire [LANES*64-1:0] a_lane, b_lane, byp_lane;
  genvar lr, lc;
  generate
    for (lc = 0; lc < C; lc = lc + 1) begin : g_opc
      for (lr = 0; lr < R; lr = lr + 1) begin : g_opr
        reg [63:0] a_q, b_q, byp_q;
        (* keep *)
        always @(posedge clk) begin
          a_q   <= a_mux[lr*64 +: 64];
          b_q   <= b_mux[lc*64 +: 64];
          byp_q <= byp_mux[(lc*R + lr)*64 +: 64];
        end
        assign a_lane[(lc*R + lr)*64 +: 64]   = a_q;
        assign b_lane[(lc*R + lr)*64 +: 64]   = b_q;
        assign byp_lane[(lc*R + lr)*64 +: 64] = byp_q;
      end
    end
  endgenerate

  cov_engine_lanes #(.ROWS(R), .COLS(C)) u_lanes (
    .clk (clk), .rst (core_rst),
    .valid_i (p_validis), .mask_i (p_maskis), .first_i (p_firstis), .byp_i (p_bypis),
    .a_i (a_lane), .b_i (b_lane), .byp_data_i (byp_lane), .res_o (res)
  );

  // ---------------------------------------------------------------------------
  // results -> tile buffer -> serialiser -> gearbox -> skid buffer -> m_axis
  // ---------------------------------------------------------------------------
  wire ob_wr = res_last && ((p_phasepd == PH_L) || (p_phasepd == PH_F));
  wire                    ch_valid, ch_last, ch_ready;
  wire [OCW-1:0]          ch_n;
  wire [OUT_WORDS*64-1:0] ch_data;
  wire                    bt_valid, bt_ready, bt_last;
  wire [OCW-1:0]          bt_n;
  wire [OUT_WORDS*64-1:0] bt_data;
  wire [OUT_WORDS*8-1:0]  bt_keep;
  wire [OCW-1:0]          m_n;
  wire                    out_rst = flush || job_start;
  // results computed during the input stay in the tile buffer and the gearbox
  // until the input has ended without error (an input error sends nothing)
  wire                    out_hold = (state_q != S_RUN);
  wire                    sk_ready;

  cov_engine_obuf #(.LANES(LANES), .OUT_WORDS(OUT_WORDS), .DEPTH(OB_TILES)) u_obuf (
    .clk (clk), .rst (out_rst),
    .wr_i (ob_wr), .wr_mask_i (p_maskpd), .wr_last_i (p_jlastpd), .wr_data_i (res),
    .rd_o (ob_rd),
    .ch_valid_o (ch_valid), .ch_n_o (ch_n), .ch_last_o (ch_last), .ch_data_o (ch_data),
    .ch_ready_i (ch_ready)
  );

  cov_engine_opack #(.OUT_WORDS(OUT_WORDS)) u_opack (
    .clk (clk), .rst (out_rst),
    .in_valid_i (ch_valid), .in_n_i (ch_n), .in_last_i (ch_last), .in_data_i (ch_data),
    .in_ready_o (ch_ready),
    .beat_valid_o (bt_valid), .beat_ready_i (bt_ready), .beat_data_o (bt_data),
    .beat_keep_o (bt_keep), .beat_n_o (bt_n), .beat_last_o (bt_last)
  );

  cov_engine_skid #(.WIDTH(OUT_WORDS*64 + OUT_WORDS*8 + OCW + 1)) u_skid (
    .clk (clk), .rst (out_rst),
    .s_data_i ({bt_last, bt_n, bt_keep, bt_data}), .s_valid_i (bt_valid && !out_hold),
    .s_ready_o (sk_ready),
    .m_data_o ({m_axis_tlast, m_n, m_axis_tkeep, m_axis_tdata}), .m_valid_o (m_axis_tvalid),
    .m_ready_i (m_axis_tready)
  );

  assign bt_ready = sk_ready && !out_hold;

  wire unused_ok = ^{ex_nn_q[31], ex_ns_q[31], p_ct3, p_rt3, p_rtbp, p_word3};

  wire m_fire = m_axis_tvalid && m_axis_tready;
  assign out_last = m_fire && m_axis_tlast;

  reg [31:0] sent_q;      // result words handed over (OUT_COUNT)
  always @(posedge clk) begin
    if (out_rst) sent_q <= 32'd0;
    else if (m_fire) sent_q <= sent_q + {{(32 - OCW){1'b0}}, m_n};
  end
  assign sent = sent_q;

  // ---------------------------------------------------------------------------
  // status phase
  // ---------------------------------------------------------------------------
  always @* begin
    case (state_q)
      S_INPUT:   phase_st = 4'd1;
      S_DISCARD: phase_st = 4'd7;
      S_RUN:     phase_st = comp_q ? {2'b00, sched_phase} + 4'd2 : 4'd6;
      default:   phase_st = 4'd0;
    endcase
  end



endmodule
`default_nettype wire
