// Formal wrapper of rtl/cov_engine_regs.v (the AXI4-Lite slave and register file).
// The master side is free within the AXI4-Lite rules (valid held until ready, payload
// stable while waiting, AW and W in any order and with any skew); the status inputs
// are free. Everything checked is visible at the slave's ports:
//   a_b_hold / a_r_hold   a response, once valid, holds (and its payload) until ready
//   a_b_noreq / a_r_noreq no response without an accepted request not yet answered
//   a_w_one / a_r_one     at most one write (AW + W) and one read outstanding (documented)
//   a_b_due / a_r_due     an accepted request has its response valid (none is lost)
//   a_w_accept            AW and W both present, whatever order they came in, and no write
//   a_r_accept            outstanding: accepted in that cycle (no deadlock on any skew)
//   a_rdata               read data = a shadow model of the register map of rtl/README.md
//                         (RW registers incl. DV_COLS.PACKED, status and counter words as
//                         the status inputs at the read, the constants of this build incl.
//                         VERSION 2.0, FP_LATENCY, GEOMETRY, IN_WORDS; CTRL and unmapped
//                         addresses read 0; only the latched *_HI words are not modelled)
//   a_w_pair              AW and W are taken in the same cycle (the module's rule)
//   a_ctrl                CTRL bits are one-cycle pulses, one per write that sets them
module fv_regs (
  input wire        clk,
  input wire        rst,
  input wire [11:0] s_axil_awaddr,
  input wire [2:0]  s_axil_awprot,
  input wire        s_axil_awvalid,
  input wire [31:0] s_axil_wdata,
  input wire [3:0]  s_axil_wstrb,
  input wire        s_axil_wvalid,
  input wire        s_axil_bready,
  input wire [11:0] s_axil_araddr,
  input wire [2:0]  s_axil_arprot,
  input wire        s_axil_arvalid,
  input wire        s_axil_rready,
  input wire        st_busy_i,
  input wire        st_done_i,
  input wire [7:0]  st_err_i,
  input wire [3:0]  st_phase_i,
  input wire [63:0] st_cycles_i,
  input wire [63:0] st_compute_i,
  input wire [63:0] st_muls_i,
  input wire [31:0] st_in_count_i,
  input wire [31:0] st_out_count_i,
  input wire [31:0] st_expect_in_i,
  input wire [31:0] st_expect_out_i
);
  wire        awready, wready, bvalid, arready, rvalid;
  wire [1:0]  bresp, rresp;
  wire [31:0] rdata;
  wire [15:0] cfg_n, cfg_state;
  wire        cfg_pf;
  wire [12:0] cfg_cols;
  wire        cfg_pack;
  wire        c_start, c_soft, c_clear;

  // non-default constants (IN_WORDS 2, the FP latencies 10 / 7 of fp_latency.vh with
  // G = FP_ADD_LATENCY + 1): a hard-wired register value shows as an a_rdata failure
  cov_engine_regs #(.LANES(6), .MAX_N(4), .MAX_STATE(25), .OUT_WORDS(2), .IN_WORDS(2),
                    .LANE_ROWS(6), .LANE_COLS(1), .FP_MUL_LAT(10), .FP_ADD_LAT(7),
                    .INTERLEAVE(8), .OP_DEPTH(4)) dut (
    .clk (clk), .rst (rst),
    .s_axil_awaddr (s_axil_awaddr), .s_axil_awprot (s_axil_awprot),
    .s_axil_awvalid (s_axil_awvalid), .s_axil_awready (awready),
    .s_axil_wdata (s_axil_wdata), .s_axil_wstrb (s_axil_wstrb),
    .s_axil_wvalid (s_axil_wvalid), .s_axil_wready (wready),
    .s_axil_bresp (bresp), .s_axil_bvalid (bvalid), .s_axil_bready (s_axil_bready),
    .s_axil_araddr (s_axil_araddr), .s_axil_arprot (s_axil_arprot),
    .s_axil_arvalid (s_axil_arvalid), .s_axil_arready (arready),
    .s_axil_rdata (rdata), .s_axil_rresp (rresp), .s_axil_rvalid (rvalid),
    .s_axil_rready (s_axil_rready),
    .cfg_n_o (cfg_n), .cfg_state_o (cfg_state), .cfg_padd_mode_o (cfg_pf),
    .cfg_dv_cols_o (cfg_cols), .cfg_dv_pack_o (cfg_pack),
    .ctrl_start_o (c_start), .ctrl_soft_reset_o (c_soft), .ctrl_clear_o (c_clear),
    .st_busy_i (st_busy_i), .st_done_i (st_done_i), .st_err_i (st_err_i),
    .st_phase_i (st_phase_i), .st_cycles_i (st_cycles_i), .st_compute_i (st_compute_i),
    .st_muls_i (st_muls_i), .st_in_count_i (st_in_count_i),
    .st_out_count_i (st_out_count_i), .st_expect_in_i (st_expect_in_i),
    .st_expect_out_i (st_expect_out_i)
  );

  reg f_past = 1'b0;
  always @(posedge clk) f_past <= 1'b1;
  initial assume (rst);

  // ---- AXI4-Lite master rules (assumptions)
  always @(posedge clk) begin
    if (rst) begin
      assume (!s_axil_awvalid && !s_axil_wvalid && !s_axil_arvalid);
    end else if (f_past && !$past(rst)) begin
      if ($past(s_axil_awvalid && !awready))
        assume (s_axil_awvalid && (s_axil_awaddr == $past(s_axil_awaddr)));
      if ($past(s_axil_wvalid && !wready))
        assume (s_axil_wvalid && (s_axil_wdata == $past(s_axil_wdata)));
      if ($past(s_axil_arvalid && !arready))
        assume (s_axil_arvalid && (s_axil_araddr == $past(s_axil_araddr)));
    end
  end

  wire aw_fire = s_axil_awvalid && awready;
  wire w_fire  = s_axil_wvalid && wready;
  wire b_fire  = bvalid && s_axil_bready;
  wire ar_fire = s_axil_arvalid && arready;
  wire r_fire  = rvalid && s_axil_rready;

  // ---- outstanding requests (accepted, not yet answered)
  reg [1:0] n_aw, n_w, n_ar;
  reg [11:0] aw_q;
  reg [31:0] w_q;
  always @(posedge clk) begin
    if (rst) begin
      n_aw <= 2'd0;
      n_w  <= 2'd0;
      n_ar <= 2'd0;
    end else begin
      n_aw <= n_aw + {1'b0, aw_fire} - {1'b0, b_fire};
      n_w  <= n_w + {1'b0, w_fire} - {1'b0, b_fire};
      n_ar <= n_ar + {1'b0, ar_fire} - {1'b0, r_fire};
    end
    if (aw_fire) aw_q <= s_axil_awaddr;
    if (w_fire)  w_q  <= s_axil_wdata;
  end

  // ---- shadow register map: a write takes effect when its AW and W are both in
  wire        aw_in  = aw_fire || (n_aw != 2'd0);
  wire        w_in   = w_fire || (n_w != 2'd0);
  reg         applied;                 // the outstanding pair has been applied
  wire        apply  = aw_in && w_in && !applied;
  wire [11:0] a_addr = aw_fire ? s_axil_awaddr : aw_q;
  wire [31:0] a_data = w_fire ? s_axil_wdata : w_q;
  wire [11:0] a_word = {a_addr[11:2], 2'b00};
  reg  [15:0] sh_n, sh_state;
  reg         sh_pf;
  reg  [12:0] sh_cols;
  reg         sh_pack;
  always @(posedge clk) begin
    if (rst) begin
      applied  <= 1'b0;
      sh_n     <= 16'd0;
      sh_state <= 16'd13;
      sh_pf    <= 1'b0;
      sh_cols  <= 13'h1FFF;
      sh_pack  <= 1'b0;
    end else begin
      if (apply) applied <= 1'b1;
      if (b_fire) applied <= 1'b0;
      if (apply) begin
        case (a_word)
          12'h010: sh_n     <= a_data[15:0];
          12'h014: sh_state <= a_data[15:0];
          12'h018: sh_pf    <= a_data[0];
          12'h01C: begin
            sh_cols <= a_data[12:0];
            sh_pack <= a_data[15];
          end
          default: ;
        endcase
      end
    end
  end

  // expected read data, taken when AR is accepted (modelled addresses only)
  wire [11:0] r_word = {s_axil_araddr[11:2], 2'b00};
  reg  [31:0] r_exp;
  reg         r_known;
  always @* begin
    r_known = 1'b1;
    case (r_word)
      12'h000: r_exp = 32'd0;
      12'h004: r_exp = {12'd0, st_phase_i, st_err_i, 5'd0, (st_err_i != 8'd0), st_done_i,
                        st_busy_i};
      12'h008: r_exp = {24'd0, st_err_i};
      12'h010: r_exp = {16'd0, sh_n};
      12'h014: r_exp = {16'd0, sh_state};
      12'h018: r_exp = {31'd0, sh_pf};
      12'h01C: r_exp = {16'd0, sh_pack, 2'd0, sh_cols};
      12'h020: r_exp = st_cycles_i[31:0];
      12'h028: r_exp = st_compute_i[31:0];
      12'h030: r_exp = st_muls_i[31:0];
      12'h038: r_exp = st_in_count_i;
      12'h03C: r_exp = st_out_count_i;
      12'h040: r_exp = st_expect_in_i;
      12'h044: r_exp = st_expect_out_i;
      12'h080: r_exp = 32'h434F5645;
      12'h084: r_exp = 32'h00020000;
      12'h088: r_exp = 32'd6;
      12'h08C: r_exp = 32'd4;
      12'h090: r_exp = 32'd25;
      12'h094: r_exp = 32'h0001340B;
      12'h098: r_exp = 32'd2;
      12'h09C: r_exp = {16'd0, 8'd7, 8'd10};
      12'h0A0: r_exp = {8'd4, 8'd8, 8'd1, 8'd6};
      12'h0A4: r_exp = 32'd2;
      12'h024, 12'h02C, 12'h034: begin   // *_HI: latched by the last *_LO read
        r_exp = 32'd0;
        r_known = 1'b0;
      end
      default: r_exp = 32'd0;             // unmapped: 0
    endcase
  end
  reg [31:0] r_exp_q;
  reg        r_known_q;
  always @(posedge clk) begin
    if (ar_fire) begin
      r_exp_q   <= r_exp;
      r_known_q <= r_known;
    end
  end

  // ---- assertions
  always @(posedge clk) begin
    if (f_past && !$past(rst) && !rst) begin
      if ($past(bvalid && !s_axil_bready)) a_b_hold: assert (bvalid && (bresp == $past(bresp)));
      if ($past(rvalid && !s_axil_rready))
        a_r_hold: assert (rvalid && (rdata == $past(rdata)) && (rresp == $past(rresp)));
      a_ctrl: assert ((c_start == $past(apply && (a_word == 12'h000) && a_data[0])) &&
                      (c_soft == $past(apply && (a_word == 12'h000) && a_data[1])) &&
                      (c_clear == $past(apply && (a_word == 12'h000) && a_data[2])));
    end
    if (f_past && !rst) begin
      if (b_fire) a_b_noreq: assert ((n_aw != 2'd0) && (n_w != 2'd0));
      if (r_fire) a_r_noreq: assert (n_ar != 2'd0);
      a_w_one: assert ((n_aw <= 2'd1) && (n_w <= 2'd1));
      a_r_one: assert (n_ar <= 2'd1);
      // the slave takes AW and W in the same cycle (its documented behaviour), and the
      // wrapper's own bookkeeping is consistent (these two also close the induction)
      a_w_pair: assert (n_aw == n_w);
      l_applied: assert (applied == ((n_aw != 2'd0) && (n_w != 2'd0)));
      a_b_due: assert (bvalid == ((n_aw != 2'd0) && (n_w != 2'd0)));
      a_r_due: assert (rvalid == (n_ar != 2'd0));
      if (s_axil_awvalid && s_axil_wvalid && (n_aw == 2'd0) && (n_w == 2'd0))
        a_w_accept: assert (awready && wready);
      if (s_axil_arvalid && (n_ar == 2'd0)) a_r_accept: assert (arready);
      if (rvalid && r_known_q) a_rdata: assert ((rdata == r_exp_q) && (rresp == 2'b00));
      if (bvalid) a_bresp: assert (bresp == 2'b00);
      // the configuration outputs are the shadow registers
      a_cfg: assert ((cfg_n == sh_n) && (cfg_state == sh_state) && (cfg_pf == sh_pf) &&
                     (cfg_cols == sh_cols) && (cfg_pack == sh_pack));
    end
  end
endmodule
