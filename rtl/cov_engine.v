// cov_engine: covariance augmentation engine (top).
//
// For a prior P (N x N) and n new features it computes, in binary64 and in the
// evaluation order of DESIGN.md section 3,
//   L_k  = dv_k Pv                 (6 x N, Pv = P[0:13, :])
//   F_kj = (dv_k P_vv) dv_j'       (k > j)
//   F_kk = (dv_k P_vv) dv_k' + dd_k Padd_k dd_k'   (lower triangle)
// and streams L_k and the lower triangle of the new block out while it
// computes. Register map, stream formats and the cycle model: rtl/README.md.
//
// Structure: AXI4-Lite register file (cov_engine_regs), input stream ->
// operand buffers (Pv, dv, dd, Padd), tile scheduler (cov_engine_sched), ROWS x
// COLS MAC lanes (cov_engine_lanes), kept intermediates S_k = dv_k P_vv, T_k =
// dd_k Padd_k and D_k, and the result FIFO / stream master (cov_engine_ofifo).
//
// Pipeline of one op (one step of one tile), stage numbers from the scheduler:
//   0          scheduler op, buffer read addresses
//   1          buffer data, operand routing, fp_mul issue
//   1+Lm       fp_add issue (x = feedback or +0.0, y = product or D_k / +0.0)
//   1+Lm+La    chain value; on the last step it is written to S / T / D / FIFO
module cov_engine #(
  parameter integer LANES       = 36,
  parameter integer MAX_N       = 64,
  parameter integer MAX_STATE   = 613,
  parameter integer OUT_WORDS   = 4,
  parameter integer OFIFO_WORDS = 512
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

  input  wire [63:0]             s_axis_tdata,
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
  // geometry
  // ---------------------------------------------------------------------------
  localparam integer R    = (LANES <= 6) ? LANES : 6;        // lane rows
  localparam integer C    = (LANES <= 6) ? 1 : LANES / 6;    // lane columns
  localparam integer LM   = FP_MUL_LATENCY;
  localparam integer LA   = FP_ADD_LATENCY;
  localparam integer PD   = 1 + LM + LA;
  localparam integer KW   = $clog2(MAX_N + 1);
  localparam integer CTW  = $clog2(MAX_STATE + 1) + 1;
  localparam integer FW   = $clog2(OFIFO_WORDS) + 1;

  localparam integer PVC  = (MAX_STATE + C - 1) / C;   // Pv words per row per bank
  localparam integer SW   = (13 + C - 1) / C;          // S_k words per row per bank
  localparam integer TW   = (3 + C - 1) / C;
  localparam integer DW   = 6 / C;

  localparam integer PV_D = 13 * PVC;
  localparam integer DV_D = 13 * MAX_N;
  localparam integer DD_D = 3 * MAX_N;
  localparam integer S_D  = SW * MAX_N;
  localparam integer T_D  = TW * MAX_N;
  localparam integer D_D  = DW * MAX_N;
  localparam integer PV_A = $clog2(PV_D);
  localparam integer DV_A = $clog2(DV_D);
  localparam integer DD_A = $clog2(DD_D);
  localparam integer S_A  = (S_D > 1) ? $clog2(S_D) : 1;
  localparam integer T_A  = (T_D > 1) ? $clog2(T_D) : 1;
  localparam integer D_A  = (D_D > 1) ? $clog2(D_D) : 1;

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
  wire        ctrl_start, ctrl_soft_reset, ctrl_clear;

  reg  [1:0]  state_q;
  reg         busy_q, done_q;
  reg  [7:0]  err_q;
  reg  [63:0] cycles_q, compute_q, muls_q;
  reg  [31:0] in_count_q;
  reg  [3:0]  phase_st;
  wire [31:0] sent;

  wire [31:0] cfg_n32     = {16'd0, cfg_n};
  wire [31:0] cfg_state32 = {16'd0, cfg_state};
  wire [31:0] expect_in   = 32'd13 * cfg_state32 + 32'd96 * cfg_n32 +
                            (cfg_pf ? 32'd9 * cfg_n32 : 32'd9);
  wire [31:0] expect_out  = 32'd6 * cfg_n32 * cfg_state32 +
                            32'd18 * cfg_n32 * (cfg_n32 - 32'd1) + 32'd21 * cfg_n32;

  cov_engine_regs #(
    .ADDR_W(12), .LANES(LANES), .MAX_N(MAX_N), .MAX_STATE(MAX_STATE),
    .OUT_WORDS(OUT_WORDS), .LANE_ROWS(R), .LANE_COLS(C),
    .FP_MUL_LAT(LM), .FP_ADD_LAT(LA)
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
    .cfg_dv_cols_o (cfg_dv_cols),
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
  reg  [15:0]   nst_q;
  reg           pf_q;
  reg  [31:0]   exp_in_q, exp_out_q;
  reg           comp_q;
  reg  [12:0]   dv_cols_q;    // dv columns that take part in the L and F chains
  reg  [3:0]    kcols_q;      // their number K
  reg  [3:0]    col_list_q [0:13];
  reg           cols_nz_q;    // a word of a skipped dv column was not +-0.0

  // the K columns of DV_COLS in increasing order (entry 13: the bypass step)
  reg [3:0] col_list_c [0:13];
  reg [3:0] kcols_c;
  integer cj;
  always @* begin
    kcols_c = 4'd0;
    for (cj = 0; cj < 14; cj = cj + 1) col_list_c[cj] = 4'd0;
    for (cj = 0; cj < 13; cj = cj + 1) begin
      if (cfg_dv_cols[cj]) begin
        col_list_c[kcols_c] = cj[3:0];
        kcols_c = kcols_c + 4'd1;
      end
    end
  end

  // input position (see the input stream section)
  localparam [1:0] SEC_PV = 2'd0, SEC_DV = 2'd1, SEC_DD = 2'd2, SEC_PA = 2'd3;
  reg [1:0]    sec_q;
  reg [3:0]    in_r_q;
  reg [15:0]   in_c_q;         // column (Pv), or j
  reg [15:0]   in_cq_q;        // Pv column / C
  reg [7:0]    in_cb_q;        // Pv column % C
  reg [KW-1:0] in_k_q;
  wire [7:0] cfg_err = (cfg_n == 16'd0)                      ? E_N_ZERO :
                       (cfg_n > MAX_N[15:0])                 ? E_N_RANGE :
                       ((cfg_state < 16'd13) ||
                        (cfg_state > MAX_STATE[15:0]))        ? E_STATE :
                       (cfg_dv_cols == 13'd0)                ? E_COLS : E_OK;
  wire job_start = ctrl_start && (state_q == S_IDLE) && (cfg_err == E_OK);

  wire in_fire   = s_axis_tvalid && s_axis_tready;
  wire in_last   = (in_count_q + 32'd1 == exp_in_q);
  wire beat;
  wire [$clog2(OUT_WORDS + 1)-1:0] beat_words;
  wire sched_done;
  wire out_last  = beat && (sent + {{(32 - $clog2(OUT_WORDS + 1)){1'b0}}, beat_words}
                            == exp_out_q);

  wire in_wr = in_fire && (state_q == S_INPUT);
  // a dv word in a column DV_COLS leaves out must be +0.0 or -0.0
  wire word_nz = (sec_q == SEC_DV) && !dv_cols_q[in_c_q[3:0]] && (s_axis_tdata[62:0] != 63'd0);

  assign s_axis_tready = (state_q == S_INPUT) || (state_q == S_DISCARD);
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
      n_q        <= {KW{1'b0}};
      nst_q      <= 16'd13;
      pf_q       <= 1'b0;
      exp_in_q   <= 32'd0;
      exp_out_q  <= 32'd0;
      dv_cols_q  <= 13'h1FFF;
      kcols_q    <= 4'd13;
      cols_nz_q  <= 1'b0;
    end else begin
      if (busy_q) cycles_q <= cycles_q + 64'd1;
      if (comp_q) compute_q <= compute_q + 64'd1;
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
            nst_q     <= cfg_state;
            pf_q      <= cfg_pf;
            exp_in_q  <= expect_in;
            exp_out_q <= expect_out;
            dv_cols_q <= cfg_dv_cols;
            kcols_q   <= kcols_c;
            cols_nz_q <= 1'b0;
          end
        end
      end
      case (state_q)
        S_INPUT: if (in_fire) begin
          in_count_q <= in_count_q + 32'd1;
          if (word_nz) cols_nz_q <= 1'b1;
          if (s_axis_tlast && !in_last) begin
            err_q   <= E_SHORT;
            done_q  <= 1'b1;
            busy_q  <= 1'b0;
            state_q <= S_IDLE;
          end else if (in_last) begin
            if (s_axis_tlast && (cols_nz_q || word_nz)) begin
              err_q   <= E_COLS_NZ;
              done_q  <= 1'b1;
              busy_q  <= 1'b0;
              state_q <= S_IDLE;
            end else if (s_axis_tlast) begin
              state_q <= S_RUN;
              comp_q  <= 1'b1;
            end else begin
              err_q   <= E_LONG;
              state_q <= S_DISCARD;
            end
          end
        end
        S_DISCARD: if (in_fire) begin
          in_count_q <= in_count_q + 32'd1;
          if (s_axis_tlast) begin
            done_q  <= 1'b1;
            busy_q  <= 1'b0;
            state_q <= S_IDLE;
          end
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

  // ---------------------------------------------------------------------------
  // input stream -> operand buffers
  // ---------------------------------------------------------------------------


  always @(posedge clk) begin
    if (job_start) begin
      for (cj = 0; cj < 14; cj = cj + 1) col_list_q[cj] <= col_list_c[cj];
    end
  end

  always @(posedge clk) begin
    if (core_rst || job_start) begin
      sec_q   <= SEC_PV;
      in_r_q  <= 4'd0;
      in_c_q  <= 16'd0;
      in_cq_q <= 16'd0;
      in_cb_q <= 8'd0;
      in_k_q  <= {KW{1'b0}};
    end else if (in_wr) begin
      case (sec_q)
        SEC_PV: begin
          if (in_c_q == nst_q - 16'd1) begin
            in_c_q  <= 16'd0;
            in_cq_q <= 16'd0;
            in_cb_q <= 8'd0;
            if (in_r_q == 4'd12) begin
              in_r_q <= 4'd0;
              sec_q  <= SEC_DV;
            end else begin
              in_r_q <= in_r_q + 4'd1;
            end
          end else begin
            in_c_q <= in_c_q + 16'd1;
            if (in_cb_q == C[7:0] - 8'd1) begin
              in_cb_q <= 8'd0;
              in_cq_q <= in_cq_q + 16'd1;
            end else begin
              in_cb_q <= in_cb_q + 8'd1;
            end
          end
        end
        SEC_DV: begin
          if (in_c_q == 16'd12) begin
            in_c_q <= 16'd0;
            if (in_r_q == 4'd5) begin
              in_r_q <= 4'd0;
              sec_q  <= SEC_DD;
            end else begin
              in_r_q <= in_r_q + 4'd1;
            end
          end else begin
            in_c_q <= in_c_q + 16'd1;
          end
        end
        SEC_DD: begin
          if (in_c_q == 16'd2) begin
            in_c_q <= 16'd0;
            if (in_r_q == 4'd5) begin
              in_r_q <= 4'd0;
              if (in_k_q == n_q - {{(KW - 1){1'b0}}, 1'b1}) begin
                in_k_q <= {KW{1'b0}};
                sec_q  <= SEC_PA;
              end else begin
                in_k_q <= in_k_q + {{(KW - 1){1'b0}}, 1'b1};
                sec_q  <= SEC_DV;
              end
            end else begin
              in_r_q <= in_r_q + 4'd1;
            end
          end else begin
            in_c_q <= in_c_q + 16'd1;
          end
        end
        default: begin  // SEC_PA, row-major 3 x 3
          if (in_c_q == 16'd2) begin
            in_c_q <= 16'd0;
            if (in_r_q == 4'd2) begin
              in_r_q <= 4'd0;
              in_k_q <= in_k_q + {{(KW - 1){1'b0}}, 1'b1};
            end else begin
              in_r_q <= in_r_q + 4'd1;
            end
          end else begin
            in_c_q <= in_c_q + 16'd1;
          end
        end
      endcase
    end
  end

  // ---------------------------------------------------------------------------
  // scheduler
  // ---------------------------------------------------------------------------
  reg  [FW-1:0]  oused_q;
  wire [FW-1:0]  ofree = OFIFO_WORDS[FW-1:0] - oused_q;
  wire           grp_start;
  wire [FW-1:0]  grp_words;
  wire           op_valid, op_first, op_last, op_byp, op_diag;
  wire [1:0]     op_phase, sched_phase;
  wire [3:0]     op_step;
  wire [KW-1:0]  op_k, op_j;
  wire [CTW-1:0] op_ct;
  wire [2:0]     op_rt;
  wire [LANES-1:0] op_mask;
  wire [5:0]     op_nmul;

  // n_q / nst_q are written at the job_start edge: hand the scheduler the
  // configuration values in that cycle
  wire [KW-1:0] sched_n     = job_start ? cfg_n[KW-1:0] : n_q;
  wire [15:0]   sched_state = job_start ? cfg_state : nst_q;

  cov_engine_sched #(
    .ROWS(R), .COLS(C),
    .KW(KW), .CTW(CTW), .FW(FW)
  ) u_sched (
    .clk (clk), .rst (core_rst),
    .start_i (job_start), .n_i (sched_n), .state_i (sched_state), .kcols_i (kcols_q),
    .go_i (state_q == S_RUN),
    .ofree_i (ofree),
    .grp_start_o (grp_start), .grp_words_o (grp_words),
    .op_valid_o (op_valid), .op_phase_o (op_phase), .op_step_o (op_step),
    .op_first_o (op_first), .op_last_o (op_last), .op_byp_o (op_byp),
    .op_diag_o (op_diag), .op_k_o (op_k), .op_j_o (op_j), .op_ct_o (op_ct),
    .op_rt_o (op_rt), .op_mask_o (op_mask), .op_nmul_o (op_nmul),
    .phase_o (sched_phase), .done_o (sched_done)
  );


  always @(posedge clk) begin
    if (core_rst || job_start) oused_q <= {FW{1'b0}};
    else oused_q <= oused_q + (grp_start ? grp_words : {FW{1'b0}})
                            - (beat ? {{(FW - $clog2(OUT_WORDS + 1)){1'b0}}, beat_words}
                                    : {FW{1'b0}});
  end

  // ---------------------------------------------------------------------------
  // op pipeline (stages 1 .. PD)
  // ---------------------------------------------------------------------------
  reg             p_valid [1:PD];
  reg [1:0]       p_phase [1:PD];
  reg             p_last  [1:PD];
  reg             p_byp   [1:PD];
  reg             p_diag  [1:PD];
  reg [KW-1:0]    p_k     [1:PD];
  reg [CTW-1:0]   p_ct    [1:PD];
  reg [2:0]       p_rt    [1:PD];
  reg [LANES-1:0] p_mask  [1:PD];
  reg [3:0]       p_step  [1:PD];
  reg             p_first1;
  reg [5:0]       p_nmul1;
  integer st;
  always @(posedge clk) begin
    if (core_rst) begin
      for (st = 1; st <= PD; st = st + 1) p_valid[st] <= 1'b0;
    end else begin
      p_valid[1] <= op_valid;
      for (st = 2; st <= PD; st = st + 1) p_valid[st] <= p_valid[st-1];
    end
    p_phase[1] <= op_phase;
    p_last[1]  <= op_last;
    p_byp[1]   <= op_byp;
    p_diag[1]  <= op_diag;
    p_k[1]     <= op_k;
    p_ct[1]    <= op_ct;
    p_rt[1]    <= op_rt;
    p_mask[1]  <= op_mask;
    p_step[1]  <= op_step;
    p_first1   <= op_first;
    p_nmul1    <= op_nmul;
    for (st = 2; st <= PD; st = st + 1) begin
      p_phase[st] <= p_phase[st-1];
      p_last[st]  <= p_last[st-1];
      p_byp[st]   <= p_byp[st-1];
      p_diag[st]  <= p_diag[st-1];
      p_k[st]     <= p_k[st-1];
      p_ct[st]    <= p_ct[st-1];
      p_rt[st]    <= p_rt[st-1];
      p_mask[st]  <= p_mask[st-1];
      p_step[st]  <= p_step[st-1];
    end
  end

  always @(posedge clk) begin
    if (core_rst || job_start) muls_q <= 64'd0;
    else if (p_valid[1]) muls_q <= muls_q + {58'd0, p_nmul1};
  end

  // ---------------------------------------------------------------------------
  // operand buffers
  // ---------------------------------------------------------------------------
  // Address arithmetic is done in 32 bits and sliced to the RAM address width.
  /* verilator lint_off UNUSEDSIGNAL */
  // L and F chains run over the DV_COLS columns only (step s -> column col_list[s])
  wire [3:0]  op_col    = ((op_phase == PH_L) || (op_phase == PH_F)) ? col_list_q[op_step]
                                                                     : op_step;
  wire [31:0] op_step32 = {28'd0, op_col};
  wire [31:0] op_k32    = {{(32 - KW){1'b0}}, op_k};
  wire [31:0] op_j32    = {{(32 - KW){1'b0}}, op_j};
  wire [31:0] op_ct32   = {{(32 - CTW){1'b0}}, op_ct};
  wire [31:0] s_div32   = op_step32 / C;
  wire [31:0] dv_feat32 = (op_phase == PH_L) ? op_k32 : op_j32;
  // stage-0 read addresses
  wire [31:0] pv_ra32 = op_step32 * PVC + op_ct32;
  wire [31:0] dv_ra32 = dv_feat32 * 13 + op_step32;
  wire [31:0] dd_ra32 = op_k32 * 3 + op_step32;
  wire [31:0] pa_ra32 = (pf_q ? op_k32 * 3 : 32'd0) + op_step32;
  wire [31:0] s_ra32  = op_k32 * SW + s_div32;
  wire [31:0] t_ra32  = op_k32 * TW + s_div32;
  // D_k is read at stage LM, so that it meets the adder input at stage 1 + LM
  wire [31:0] d_ra32  = {{(32 - KW){1'b0}}, p_k[LM]} * DW + {{(32 - CTW){1'b0}}, p_ct[LM]};
  // input write addresses
  wire [31:0] in_k32  = {{(32 - KW){1'b0}}, in_k_q};
  wire [31:0] pv_wa32 = {28'd0, in_r_q} * PVC + {16'd0, in_cq_q};
  wire [31:0] dv_wa32 = in_k32 * 13 + {16'd0, in_c_q};
  wire [31:0] dd_wa32 = in_k32 * 3 + {16'd0, in_c_q};
  wire [31:0] pa_wa32 = in_k32 * 3 + {28'd0, in_r_q};
  // result write addresses (stage PD)
  wire [31:0] pk_pd32 = {{(32 - KW){1'b0}}, p_k[PD]};
  wire [31:0] pc_pd32 = {{(32 - CTW){1'b0}}, p_ct[PD]};
  wire [31:0] s_wa32  = pk_pd32 * SW + pc_pd32;
  wire [31:0] t_wa32  = pk_pd32 * TW + pc_pd32;
  wire [31:0] d_wa32  = pk_pd32 * DW + pc_pd32;
  /* verilator lint_on UNUSEDSIGNAL */

  wire [PV_A-1:0] pv_ra = pv_ra32[PV_A-1:0];
  wire [DV_A-1:0] dv_ra = dv_ra32[DV_A-1:0];
  wire [DD_A-1:0] dd_ra = dd_ra32[DD_A-1:0];
  wire [DD_A-1:0] pa_ra = pa_ra32[DD_A-1:0];
  wire [S_A-1:0]  s_ra  = s_ra32[S_A-1:0];
  wire [T_A-1:0]  t_ra  = t_ra32[T_A-1:0];
  wire [D_A-1:0]  d_ra  = d_ra32[D_A-1:0];
  wire [PV_A-1:0] pv_wa = pv_wa32[PV_A-1:0];
  wire [DV_A-1:0] dv_wa = dv_wa32[DV_A-1:0];
  wire [DD_A-1:0] dd_wa = dd_wa32[DD_A-1:0];
  wire [DD_A-1:0] pa_wa = pa_wa32[DD_A-1:0];
  wire [S_A-1:0]  s_wa  = s_wa32[S_A-1:0];
  wire [T_A-1:0]  t_wa  = t_wa32[T_A-1:0];
  wire [D_A-1:0]  d_wa  = d_wa32[D_A-1:0];
  wire s_keep = (pc_pd32 < SW);

  wire res_last = p_valid[PD] && p_last[PD];
  wire [LANES*64-1:0] res;

  wire [C*64-1:0] pv_rd;
  wire [6*64-1:0] dv_rd, dd_rd;
  wire [3*64-1:0] pa_rd;
  wire [6*C*64-1:0] s_rd, t_rd, d_rd;

  genvar b, w;
  generate
    for (b = 0; b < C; b = b + 1) begin : g_pv
      cov_engine_ram #(.WIDTH(64), .DEPTH(PV_D), .AW(PV_A)) u_ram (
        .clk (clk),
        .we_i (in_wr && (sec_q == SEC_PV) && (in_cb_q == b)),
        .waddr_i (pv_wa), .wdata_i (s_axis_tdata),
        .raddr_i (pv_ra), .rdata_o (pv_rd[b*64 +: 64])
      );
    end
    for (b = 0; b < 6; b = b + 1) begin : g_row
      cov_engine_ram #(.WIDTH(64), .DEPTH(DV_D), .AW(DV_A)) u_dv (
        .clk (clk),
        .we_i (in_wr && (sec_q == SEC_DV) && (in_r_q == b)),
        .waddr_i (dv_wa), .wdata_i (s_axis_tdata),
        .raddr_i (dv_ra), .rdata_o (dv_rd[b*64 +: 64])
      );
      cov_engine_ram #(.WIDTH(64), .DEPTH(DD_D), .AW(DD_A)) u_dd (
        .clk (clk),
        .we_i (in_wr && (sec_q == SEC_DD) && (in_r_q == b)),
        .waddr_i (dd_wa), .wdata_i (s_axis_tdata),
        .raddr_i (dd_ra), .rdata_o (dd_rd[b*64 +: 64])
      );
      // kept results: bank b holds row b; row b is lane row b % R of tiles rt = b / R
      wire row_hit = ({29'd0, p_rt[PD]} == b / R);
      wire [C*64-1:0] row_res;
      for (w = 0; w < C; w = w + 1) begin : g_w
        assign row_res[w*64 +: 64] = res[(w*R + b % R)*64 +: 64];
      end
      cov_engine_ram #(.WIDTH(C*64), .DEPTH(S_D), .AW(S_A)) u_s (
        .clk (clk),
        .we_i (res_last && (p_phase[PD] == PH_L) && row_hit && s_keep),
        .waddr_i (s_wa), .wdata_i (row_res),
        .raddr_i (s_ra), .rdata_o (s_rd[b*C*64 +: C*64])
      );
      cov_engine_ram #(.WIDTH(C*64), .DEPTH(T_D), .AW(T_A)) u_t (
        .clk (clk),
        .we_i (res_last && (p_phase[PD] == PH_T) && row_hit),
        .waddr_i (t_wa), .wdata_i (row_res),
        .raddr_i (t_ra), .rdata_o (t_rd[b*C*64 +: C*64])
      );
      cov_engine_ram #(.WIDTH(C*64), .DEPTH(D_D), .AW(D_A)) u_d (
        .clk (clk),
        .we_i (res_last && (p_phase[PD] == PH_D) && row_hit),
        .waddr_i (d_wa), .wdata_i (row_res),
        .raddr_i (d_ra), .rdata_o (d_rd[b*C*64 +: C*64])
      );
    end
    for (b = 0; b < 3; b = b + 1) begin : g_pa
      cov_engine_ram #(.WIDTH(64), .DEPTH(DD_D), .AW(DD_A)) u_ram (
        .clk (clk),
        .we_i (in_wr && (sec_q == SEC_PA) && (in_c_q == b)),
        .waddr_i (pa_wa), .wdata_i (s_axis_tdata),
        .raddr_i (pa_ra), .rdata_o (pa_rd[b*64 +: 64])
      );
    end
  endgenerate

  // ---------------------------------------------------------------------------
  // operand routing (stage 1)
  // ---------------------------------------------------------------------------
  /* verilator lint_off UNUSEDSIGNAL */
  wire [31:0] word0 = op_step32 % C;
  /* verilator lint_on UNUSEDSIGNAL */
  reg [3:0] word1;
  always @(posedge clk) word1 <= word0[3:0];

  reg [R*64-1:0] a_bus;
  reg [C*64-1:0] b_bus;
  integer ri, ci;
  reg [3:0] bank, colx;
  always @* begin
    for (ri = 0; ri < R; ri = ri + 1) begin
      bank = {1'b0, p_rt[1]} * R[3:0] + ri[3:0];
      case (p_phase[1])
        PH_L:    a_bus[ri*64 +: 64] = dv_rd[bank*64 +: 64];
        PH_T:    a_bus[ri*64 +: 64] = dd_rd[bank*64 +: 64];
        PH_D:    a_bus[ri*64 +: 64] = t_rd[({28'd0, bank}*C + {28'd0, word1})*64 +: 64];
        default: a_bus[ri*64 +: 64] = s_rd[({28'd0, bank}*C + {28'd0, word1})*64 +: 64];
      endcase
    end
    for (ci = 0; ci < C; ci = ci + 1) begin
      colx = {1'b0, p_ct[1][2:0]} * C[3:0] + ci[3:0];
      case (p_phase[1])
        PH_L:    b_bus[ci*64 +: 64] = pv_rd[ci*64 +: 64];
        PH_T:    b_bus[ci*64 +: 64] = (colx < 3) ? pa_rd[colx*64 +: 64] : 64'd0;
        PH_D:    b_bus[ci*64 +: 64] = dd_rd[colx*64 +: 64];
        default: b_bus[ci*64 +: 64] = dv_rd[colx*64 +: 64];
      endcase
    end
  end

  // bypass data at the adder input (stage 1 + LM): D_k for diagonal F tiles,
  // +0.0 for the other tiles of a 14-step group
  /* verilator lint_off UNUSEDSIGNAL */
  function automatic [3:0] lane_row(input integer lane);
    integer rr;
    begin
      rr = lane % R;
      lane_row = rr[3:0];
    end
  endfunction
  /* verilator lint_on UNUSEDSIGNAL */

  reg [LANES*64-1:0] byp_bus;
  integer li;
  reg [3:0] brow;
  always @* begin
    for (li = 0; li < LANES; li = li + 1) begin
      brow = {1'b0, p_rt[1+LM]} * R[3:0] + lane_row(li);
      byp_bus[li*64 +: 64] = p_diag[1+LM] ? d_rd[({28'd0, brow}*C + li / R)*64 +: 64] : 64'd0;
    end
  end

  cov_engine_lanes #(.ROWS(R), .COLS(C)) u_lanes (
    .clk (clk), .rst (core_rst),
    .valid_i (p_valid[1]), .mask_i (p_mask[1]), .first_i (p_first1), .byp_i (p_byp[1]),
    .a_i (a_bus), .b_i (b_bus), .byp_data_i (byp_bus), .res_o (res)
  );

  // ---------------------------------------------------------------------------
  // results -> FIFO -> m_axis
  // ---------------------------------------------------------------------------
  wire fifo_wr = res_last && ((p_phase[PD] == PH_L) || (p_phase[PD] == PH_F));

  cov_engine_ofifo #(
    .IN_WORDS(LANES), .OUT_WORDS(OUT_WORDS), .DEPTH(OFIFO_WORDS), .CNT_W(32)
  ) u_ofifo (
    .clk (clk), .rst (core_rst || job_start),
    .total_i (exp_out_q),
    .wr_en_i (fifo_wr), .wr_mask_i (p_mask[PD]), .wr_data_i (res),
    .m_axis_tdata (m_axis_tdata), .m_axis_tkeep (m_axis_tkeep),
    .m_axis_tvalid (m_axis_tvalid), .m_axis_tready (m_axis_tready),
    .m_axis_tlast (m_axis_tlast),
    .sent_o (sent), .beat_o (beat), .beat_words_o (beat_words)
  );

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

  wire unused_ok = ^{p_step[PD], op_diag, p_byp[PD], p_diag[PD]};

endmodule
