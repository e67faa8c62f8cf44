// Shared part of the engine-level formal wrappers (fv_engine_in / _long / _job / _hold):
// `include it inside the wrapper module. It instantiates rtl/cov_engine.v as `dut`
// (MAX_N 2, MAX_STATE 13; fp_mul / fp_add are the stand-ins of fp_standin.v), declares
// the engine's outputs and f_past, and states the reset environment.
//
// The wrapper declares before the include:
//   localparams E_LANES, E_OUT_WORDS, E_IN_WORDS   the engine's build parameters
//   localparam  E_RESET_ONCE                      reset in the first cycle, and then:
//                                                  1: none after it (resets in the middle
//                                                  of a job are the simulation's
//                                                  reset_mid_job: a free reset in every
//                                                  cycle makes a deep BMC intractable);
//                                                  0: rst free
//   the inputs it drives: rst, awaddr, awvalid, wdata, wvalid, bready, araddr, arvalid,
//   rready, s_tdata, s_tkeep, s_tvalid, s_tlast, m_ready (names as here, widths of the
//   engine's ports)
// and uses the outputs: awready, wready, bvalid, bresp, arready, rvalid, rdata, rresp,
// s_tready, m_tdata, m_tkeep, m_tvalid, m_tlast, irq, busy, and the host models' common
// signals declared here: w_fire / in_fire (a register write / an input beat taken) and
// chk (high from the second cycle after the last reset cycle: the checks' enable).
  wire                      awready, wready, bvalid, arready, rvalid;
  wire [31:0]               rdata;
  wire [1:0]                bresp, rresp;
  wire                      s_tready;
  wire [E_OUT_WORDS*64-1:0] m_tdata;
  wire [E_OUT_WORDS*8-1:0]  m_tkeep;
  wire                      m_tvalid, m_tlast, irq, busy;

  cov_engine #(.LANES(E_LANES), .MAX_N(2), .MAX_STATE(13), .OUT_WORDS(E_OUT_WORDS),
               .IN_WORDS(E_IN_WORDS), .OFIFO_WORDS(E_LANES)) dut (
    .clk (clk), .rst (rst),
    .s_axil_awaddr (awaddr), .s_axil_awprot (3'd0), .s_axil_awvalid (awvalid),
    .s_axil_awready (awready), .s_axil_wdata (wdata), .s_axil_wstrb (4'hF),
    .s_axil_wvalid (wvalid), .s_axil_wready (wready), .s_axil_bresp (bresp),
    .s_axil_bvalid (bvalid), .s_axil_bready (bready),
    .s_axil_araddr (araddr), .s_axil_arprot (3'd0), .s_axil_arvalid (arvalid),
    .s_axil_arready (arready), .s_axil_rdata (rdata), .s_axil_rresp (rresp),
    .s_axil_rvalid (rvalid), .s_axil_rready (rready),
    .s_axis_tdata (s_tdata), .s_axis_tkeep (s_tkeep),
    .s_axis_tvalid (s_tvalid), .s_axis_tready (s_tready),
    .s_axis_tlast (s_tlast),
    .m_axis_tdata (m_tdata), .m_axis_tkeep (m_tkeep), .m_axis_tvalid (m_tvalid),
    .m_axis_tready (m_ready), .m_axis_tlast (m_tlast),
    .irq (irq), .busy (busy)
  );

  reg f_past = 1'b0;
  always @(posedge clk) f_past <= 1'b1;

  wire w_fire  = awvalid && awready;
  wire in_fire = s_tvalid && s_tready;
  reg  rst_q   = 1'b1;
  always @(posedge clk) rst_q <= rst;
  wire chk     = f_past && !rst && !rst_q;
  initial assume (rst);
  generate
    if (E_RESET_ONCE) begin : g_reset_once
      always @* if (f_past) assume (!rst);
    end
  endgenerate
