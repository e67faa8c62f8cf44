`default_nettype none
// cov_engine_regs: AXI4-Lite slave and register file of cov_engine.
//
// One write and one read transaction at a time; every access answers OKAY.
// Unmapped addresses read 0; writes to them and to read-only registers are
// ignored. The register map is documented in rtl/README.md.
//
// Control bits of CTRL are write-one pulses (ctrl_start_o, ctrl_soft_reset_o,
// ctrl_clear_o, one cycle each). Reading a *_LO counter latches the matching
// *_HI word so that a LO-then-HI read pair is consistent.
module cov_engine_regs #(
  parameter integer ADDR_W    = 12,
  parameter integer LANES     = 36,
  parameter integer MAX_N     = 64,
  parameter integer MAX_STATE = 613,
  parameter integer OUT_WORDS = 4,
  parameter integer IN_WORDS  = 1,
  parameter integer LANE_ROWS = 6,
  parameter integer LANE_COLS = 6,
  parameter integer FP_MUL_LAT = 4,
  parameter integer FP_ADD_LAT = 4,
  parameter integer INTERLEAVE = 5,     // GEOMETRY[23:16]: chains per lane (G)
  parameter integer OP_DEPTH   = 4      // GEOMETRY[31:24]: op to multiplier issue
) (
  input  wire              clk,
  input  wire              rst,

  // AXI4-Lite slave
  input  wire [ADDR_W-1:0] s_axil_awaddr,
  input  wire [2:0]        s_axil_awprot,
  input  wire              s_axil_awvalid,
  output wire              s_axil_awready,
  input  wire [31:0]       s_axil_wdata,
  input  wire [3:0]        s_axil_wstrb,
  input  wire              s_axil_wvalid,
  output wire              s_axil_wready,
  output wire [1:0]        s_axil_bresp,
  output wire              s_axil_bvalid,
  input  wire              s_axil_bready,
  input  wire [ADDR_W-1:0] s_axil_araddr,
  input  wire [2:0]        s_axil_arprot,
  input  wire              s_axil_arvalid,
  output wire              s_axil_arready,
  output wire [31:0]       s_axil_rdata,
  output wire [1:0]        s_axil_rresp,
  output wire              s_axil_rvalid,
  input  wire              s_axil_rready,

  // configuration
  output reg  [15:0]       cfg_n_o,
  output reg  [15:0]       cfg_state_o,
  output reg               cfg_padd_mode_o,
  output reg  [12:0]       cfg_dv_cols_o,
  output reg               cfg_dv_pack_o,   // DV_COLS bit 15: the stream omits the other columns
  output reg               ctrl_start_o,
  output reg               ctrl_soft_reset_o,
  output reg               ctrl_clear_o,

  // status
  input  wire              st_busy_i,
  input  wire              st_done_i,
  input  wire [7:0]        st_err_i,
  input  wire [3:0]        st_phase_i,
  input  wire [63:0]       st_cycles_i,
  input  wire [63:0]       st_compute_i,
  input  wire [63:0]       st_muls_i,
  input  wire [31:0]       st_in_count_i,
  input  wire [31:0]       st_out_count_i,
  input  wire [31:0]       st_expect_in_i,
  input  wire [31:0]       st_expect_out_i
);

  generate
    if (ADDR_W != 12) begin : g_bad_addr_w
      $error("cov_engine_regs: ADDR_W must be 12 (the register map decodes 12-bit addresses)");
    end
    if ((LANES < 1) || (LANES > 255) || (FP_MUL_LAT > 255) || (FP_ADD_LAT > 255) ||
        (INTERLEAVE > 255) || (OP_DEPTH > 255)) begin : g_bad_fields
      $error("cov_engine_regs: LANES and the latencies must fit their 8-bit fields");
    end
  endgenerate

  localparam [31:0] MAGIC   = 32'h434F5645;  // "COVE"
  localparam [31:0] VERSION = 32'h00020000;  // 2.0: IN_WORDS, input order for overlap

  // ---------------------------------------------------------------------------
  // write channel: accept AW and W together, answer B
  // ---------------------------------------------------------------------------
  reg bvalid_q;
  wire wr_fire = s_axil_awvalid && s_axil_wvalid && !bvalid_q;

  assign s_axil_awready = wr_fire;
  assign s_axil_wready  = wr_fire;
  assign s_axil_bvalid  = bvalid_q;
  assign s_axil_bresp   = 2'b00;

  wire [ADDR_W-1:0] waddr = {s_axil_awaddr[ADDR_W-1:2], 2'b00};

  always @(posedge clk) begin
    ctrl_start_o      <= 1'b0;
    ctrl_soft_reset_o <= 1'b0;
    ctrl_clear_o      <= 1'b0;
    if (rst) begin
      bvalid_q        <= 1'b0;
      cfg_n_o         <= 16'd0;
      cfg_state_o     <= 16'd13;
      cfg_padd_mode_o <= 1'b0;
      cfg_dv_cols_o   <= 13'h1FFF;
      cfg_dv_pack_o   <= 1'b0;
    end else begin
      if (bvalid_q && s_axil_bready) bvalid_q <= 1'b0;
      if (wr_fire) begin
        bvalid_q <= 1'b1;
        case (waddr)
          12'h000: begin
            ctrl_start_o      <= s_axil_wdata[0];
            ctrl_soft_reset_o <= s_axil_wdata[1];
            ctrl_clear_o      <= s_axil_wdata[2];
          end
          12'h010: cfg_n_o         <= s_axil_wdata[15:0];
          12'h014: cfg_state_o     <= s_axil_wdata[15:0];
          12'h018: cfg_padd_mode_o <= s_axil_wdata[0];
          12'h01C: begin
            cfg_dv_cols_o <= s_axil_wdata[12:0];
            cfg_dv_pack_o <= s_axil_wdata[15];
          end
          default: ;
        endcase
      end
    end
  end

  // ---------------------------------------------------------------------------
  // read channel
  // ---------------------------------------------------------------------------
  reg        rvalid_q;
  reg [31:0] rdata_q;
  reg [31:0] cycles_hi_q, compute_hi_q, muls_hi_q;
  wire rd_fire = s_axil_arvalid && !rvalid_q;

  assign s_axil_arready = rd_fire;
  assign s_axil_rvalid  = rvalid_q;
  assign s_axil_rdata   = rdata_q;
  assign s_axil_rresp   = 2'b00;

  wire [ADDR_W-1:0] raddr = {s_axil_araddr[ADDR_W-1:2], 2'b00};

  reg [31:0] rd_mux;
  always @* begin
    rd_mux = 32'd0;
    case (raddr)
      12'h004: rd_mux = {12'd0, st_phase_i, st_err_i, 5'd0, (st_err_i != 8'd0),
                         st_done_i, st_busy_i};
      12'h008: rd_mux = {24'd0, st_err_i};
      12'h010: rd_mux = {16'd0, cfg_n_o};
      12'h014: rd_mux = {16'd0, cfg_state_o};
      12'h018: rd_mux = {31'd0, cfg_padd_mode_o};
      12'h01C: rd_mux = {16'd0, cfg_dv_pack_o, 2'd0, cfg_dv_cols_o};
      12'h020: rd_mux = st_cycles_i[31:0];
      12'h024: rd_mux = cycles_hi_q;
      12'h028: rd_mux = st_compute_i[31:0];
      12'h02C: rd_mux = compute_hi_q;
      12'h030: rd_mux = st_muls_i[31:0];
      12'h034: rd_mux = muls_hi_q;
      12'h038: rd_mux = st_in_count_i;
      12'h03C: rd_mux = st_out_count_i;
      12'h040: rd_mux = st_expect_in_i;
      12'h044: rd_mux = st_expect_out_i;
      12'h080: rd_mux = MAGIC;
      12'h084: rd_mux = VERSION;
      12'h088: rd_mux = LANES;
      12'h08C: rd_mux = MAX_N;
      12'h090: rd_mux = MAX_STATE;
      12'h094: rd_mux = 32'h0001340B;
      12'h098: rd_mux = OUT_WORDS;
      12'h09C: rd_mux = {16'd0, FP_ADD_LAT[7:0], FP_MUL_LAT[7:0]};
      12'h0A0: rd_mux = {OP_DEPTH[7:0], INTERLEAVE[7:0], LANE_COLS[7:0], LANE_ROWS[7:0]};
      12'h0A4: rd_mux = IN_WORDS;
      default: rd_mux = 32'd0;
    endcase
  end

  always @(posedge clk) begin
    if (rst) begin
      rvalid_q     <= 1'b0;
      rdata_q      <= 32'd0;
      cycles_hi_q  <= 32'd0;
      compute_hi_q <= 32'd0;
      muls_hi_q    <= 32'd0;
    end else begin
      if (rvalid_q && s_axil_rready) rvalid_q <= 1'b0;
      if (rd_fire) begin
        rvalid_q <= 1'b1;
        rdata_q  <= rd_mux;
        if (raddr == 12'h020) cycles_hi_q  <= st_cycles_i[63:32];
        if (raddr == 12'h028) compute_hi_q <= st_compute_i[63:32];
        if (raddr == 12'h030) muls_hi_q    <= st_muls_i[63:32];
      end
    end
  end

  // unused AXI4-Lite inputs
  wire unused_ok = ^{s_axil_awprot, s_axil_arprot, s_axil_wstrb, s_axil_wdata[31:16],
                     s_axil_awaddr[1:0], s_axil_araddr[1:0]};

endmodule
`default_nettype wire
