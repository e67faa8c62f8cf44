`default_nettype none
// Simulation-only harness around cov_engine: the clock and an ideal DMA.
//
// Not part of the hardware design; the engine inside is the synthesised RTL, unchanged.
// It stands where the FPGA's clock and DMA engine would be, so that the cocotb driver
// (fpga_sim/engine_driver.py) is woken only at job boundaries, never once per cycle:
//
// * Clock: generated here (Verilator --timing), CLK_PERIOD_PS per cycle. Nothing
//   outside the model takes part in a clock edge. Each cycle is one time step: clk rises,
//   and falls again in the same step's NBA region (a non-blocking assignment, together with
//   the design's own register updates), so the simulator's loop runs once per cycle instead
//   of twice. Only rising edges clock the design; clk is back at 0 whenever the step ends,
//   so nothing outside can (or needs to) wait on its edges: clk_period_ps tells the driver
//   the period. No #0 delay: a static #0 makes Verilator (5.04x, IEEE inactive-region
//   scheduling) evaluate every process of the design in its 'act' section, every register
//   through a delayed-assignment copy, which cost about half of the engine's simulation
//   time per cycle (bench/README.md, simulation speed).
// * Registers: the driver posts one access at a time (axil_*); a small AXI4-Lite master
//   here performs it on the engine's s_axil port (the driver sequence of rtl/README.md is
//   the driver's: it decides every access) and answers with a toggle, so an access costs
//   the driver one wake-up, not one per handshake cycle.
// * Input DMA: the driver puts the whole job's input into a C buffer
//   (fpga_sim/hdl/cov_sim_dma.cpp, reached from Python through ctypes), writes
//   dma_in_words and flips dma_arm_toggle. From the next cycle the source offers
//   IN_WORDS words a beat, read from the buffer with DPI-C, tkeep 0 for the unused words
//   of the last beat, tlast on it. It holds a beat until the engine takes it (AXI4-Stream).
// * Output DMA: every beat the engine sends is accepted (m_axis_tready high) and its
//   OUT_WORDS words are written to the C output buffer in stream order; dma_out_beats
//   counts the beats, dma_out_last is set by the beat with tlast. The driver sleeps on
//   the engine's irq (set the cycle after that beat, or by an input error) and reads
//   the buffer once.
// * Back-pressure (tests only): with bp_out_stall = s, m_axis_tready is low in about
//   s/256 of the cycles; with bp_in_gap = g, the source leaves a gap (no beat offered) in
//   about g/256 of them. Both come from one 32-bit LFSR seeded by bp_seed at reset.
//   0 / 0 (the default) is an ideal bus, so the engine's counters are those of one.
//
// A job's DMA is armed before START and is idle after the last input beat; arming again
// restarts both pointers (and clears dma_out_beats / dma_out_last).
module cov_sim_harness #(
    parameter integer LANES = 36,
    parameter integer MAX_N = 64,
    parameter integer MAX_STATE = 613,
    parameter integer OUT_WORDS = 4,
    parameter integer IN_WORDS = 1,
    parameter integer OFIFO_WORDS = 512,
    parameter integer CLK_PERIOD_PS = 8000
) (
    input  wire        rst,
    // register accesses: the driver writes axil_addr / axil_wdata / axil_write and flips
    // axil_req_toggle; the harness runs the AXI4-Lite transaction on the engine's port and
    // flips axil_ack_toggle when the response is in (axil_rdata, axil_resp)
    input  wire [11:0] axil_addr,
    input  wire [31:0] axil_wdata,
    input  wire        axil_write,
    input  wire        axil_req_toggle,
    output reg         axil_ack_toggle,
    output reg  [31:0] axil_rdata,
    output reg  [1:0]  axil_resp,
    output wire        irq,
    output wire        busy,
    output wire [31:0] clk_period_ps,
    // DMA control (one write each per job)
    input  wire [31:0] dma_in_words,
    input  wire        dma_arm_toggle,
    output reg  [31:0] dma_in_sent,    // input words the engine took
    output reg  [31:0] dma_out_beats,  // output beats accepted
    output reg         dma_out_last,   // the beat with tlast was accepted
    // back-pressure / gap patterns (tests)
    input  wire [31:0] bp_seed,
    input  wire [7:0]  bp_out_stall,
    input  wire [7:0]  bp_in_gap
);
    import "DPI-C" function longint unsigned cov_dma_in_word(input int unsigned index);
    import "DPI-C" function void cov_dma_out_word(input int unsigned index,
                                                   input longint unsigned value);

    localparam integer IW = 64 * IN_WORDS;
    localparam integer OW = 64 * OUT_WORDS;

    generate
        if (IN_WORDS != 1 && IN_WORDS != 2 && IN_WORDS != 4) begin : g_bad_in_words
            $error("IN_WORDS must be 1, 2 or 4");
        end
    endgenerate

    // ---------------------------------------------------------------- clock
    reg clk;
    initial begin
        clk = 1'b0;
        forever #(CLK_PERIOD_PS) clk = 1'b1;
    end
    // the fall: a non-blocking assignment of the rising edge itself (NBA region)
    /* verilator lint_off MULTIDRIVEN */
    always @(posedge clk) clk <= 1'b0;
    /* verilator lint_on MULTIDRIVEN */
    assign clk_period_ps = CLK_PERIOD_PS;

    // ----------------------------------------------------------------- engine
    reg  [11:0] ax_addr_q;
    reg  [31:0] ax_wdata_q;
    reg         ax_awvalid_q, ax_wvalid_q, ax_bready_q, ax_arvalid_q, ax_rready_q;
    wire        ax_awready, ax_wready, ax_bvalid, ax_arready, ax_rvalid;
    wire [1:0]  ax_bresp, ax_rresp;
    wire [31:0] ax_rdata;
    reg  [IW-1:0]          s_tdata_q;
    reg  [8*IN_WORDS-1:0]  s_tkeep_q;
    reg                    s_tvalid_q;
    reg                    s_tlast_q;
    wire                   s_tready;
    wire [OW-1:0]          m_tdata;
    wire [8*OUT_WORDS-1:0] m_tkeep;
    wire                   m_tvalid;
    wire                   m_tlast;
    reg                    m_tready_q;

    // COV_SIM_ENGINE_64BIT_INPUT: an engine from before IN_WORDS (64-bit input, no tkeep),
    // e.g. the first engine that bench.engine_simspeed compares against; fpga_sim.build
    // defines it when the RTL's cov_engine has no IN_WORDS parameter.
`ifdef COV_SIM_ENGINE_64BIT_INPUT
  `define COV_SIM_IN_WORDS_PARAM
  `define COV_SIM_IN_TKEEP_PORT
`else
  `define COV_SIM_IN_WORDS_PARAM .IN_WORDS(IN_WORDS),
  `define COV_SIM_IN_TKEEP_PORT .s_axis_tkeep(s_tkeep_q),
`endif
    cov_engine #(
        .LANES(LANES), .MAX_N(MAX_N), .MAX_STATE(MAX_STATE), `COV_SIM_IN_WORDS_PARAM
        .OUT_WORDS(OUT_WORDS), .OFIFO_WORDS(OFIFO_WORDS)
    ) u_engine (
        .clk(clk), .rst(rst),
        .s_axil_awaddr(ax_addr_q), .s_axil_awprot(3'd0),
        .s_axil_awvalid(ax_awvalid_q), .s_axil_awready(ax_awready),
        .s_axil_wdata(ax_wdata_q), .s_axil_wstrb(4'hF),
        .s_axil_wvalid(ax_wvalid_q), .s_axil_wready(ax_wready),
        .s_axil_bresp(ax_bresp), .s_axil_bvalid(ax_bvalid),
        .s_axil_bready(ax_bready_q),
        .s_axil_araddr(ax_addr_q), .s_axil_arprot(3'd0),
        .s_axil_arvalid(ax_arvalid_q), .s_axil_arready(ax_arready),
        .s_axil_rdata(ax_rdata), .s_axil_rresp(ax_rresp),
        .s_axil_rvalid(ax_rvalid), .s_axil_rready(ax_rready_q),
        .s_axis_tdata(s_tdata_q), `COV_SIM_IN_TKEEP_PORT .s_axis_tvalid(s_tvalid_q),
        .s_axis_tready(s_tready), .s_axis_tlast(s_tlast_q),
        .m_axis_tdata(m_tdata), .m_axis_tkeep(m_tkeep),
        .m_axis_tvalid(m_tvalid), .m_axis_tready(m_tready_q), .m_axis_tlast(m_tlast),
        .irq(irq), .busy(busy)
    );

    // ------------------------------------------------------ AXI4-Lite master
    reg ax_req_seen_q;
    reg ax_busy_q;
    always @(posedge clk) begin
        if (rst) begin
            ax_req_seen_q <= axil_req_toggle;
            ax_busy_q <= 1'b0;
            ax_awvalid_q <= 1'b0;
            ax_wvalid_q <= 1'b0;
            ax_bready_q <= 1'b0;
            ax_arvalid_q <= 1'b0;
            ax_rready_q <= 1'b0;
        end else if (!ax_busy_q) begin
            if (axil_req_toggle != ax_req_seen_q) begin
                ax_req_seen_q <= axil_req_toggle;
                ax_busy_q <= 1'b1;
                ax_addr_q <= axil_addr;
                ax_wdata_q <= axil_wdata;
                ax_awvalid_q <= axil_write;
                ax_wvalid_q <= axil_write;
                ax_bready_q <= axil_write;
                ax_arvalid_q <= !axil_write;
                ax_rready_q <= !axil_write;
            end
        end else begin
            if (ax_awvalid_q && ax_awready) ax_awvalid_q <= 1'b0;
            if (ax_wvalid_q && ax_wready) ax_wvalid_q <= 1'b0;
            if (ax_arvalid_q && ax_arready) ax_arvalid_q <= 1'b0;
            if (ax_bready_q && ax_bvalid) begin
                ax_bready_q <= 1'b0;
                ax_busy_q <= 1'b0;
                axil_resp <= ax_bresp;
                axil_rdata <= 32'd0;
                axil_ack_toggle <= ~axil_ack_toggle;
            end
            if (ax_rready_q && ax_rvalid) begin
                ax_rready_q <= 1'b0;
                ax_busy_q <= 1'b0;
                axil_resp <= ax_rresp;
                axil_rdata <= ax_rdata;
                axil_ack_toggle <= ~axil_ack_toggle;
            end
        end
    end
    initial axil_ack_toggle = 1'b0;

    // ------------------------------------------------- back-pressure pattern
    reg [31:0] lfsr_q;
    wire [31:0] lfsr_d = {lfsr_q[30:0], lfsr_q[31] ^ lfsr_q[21] ^ lfsr_q[1] ^ lfsr_q[0]};
    wire in_gap_c = (lfsr_q[7:0] < bp_in_gap);
    always @(posedge clk) begin
        if (rst) begin
            lfsr_q <= (bp_seed == 32'd0) ? 32'h1 : bp_seed;
            m_tready_q <= 1'b1;
        end else begin
            lfsr_q <= lfsr_d;
            m_tready_q <= (lfsr_q[15:8] >= bp_out_stall);
        end
    end

    // ------------------------------------------------------------- input DMA
    reg [31:0] in_total_q;  // words of the armed job
    reg [31:0] in_pos_q;    // next word to fetch
    reg        arm_seen_q;
    wire arm_c  = (dma_arm_toggle != arm_seen_q);
    wire take_c = s_tvalid_q && s_tready;
    wire load_c = (!s_tvalid_q || s_tready) && (in_pos_q < in_total_q) && !in_gap_c;

    integer w;
    always @(posedge clk) begin
        if (rst) begin
            in_total_q <= 32'd0;
            in_pos_q <= 32'd0;
            arm_seen_q <= dma_arm_toggle;
            s_tvalid_q <= 1'b0;
            s_tlast_q <= 1'b0;
            dma_in_sent <= 32'd0;
        end else if (arm_c) begin
            in_total_q <= dma_in_words;
            in_pos_q <= 32'd0;
            arm_seen_q <= dma_arm_toggle;
            s_tvalid_q <= 1'b0;
            s_tlast_q <= 1'b0;
            dma_in_sent <= 32'd0;
        end else begin
            if (take_c) dma_in_sent <= dma_in_sent + IN_WORDS;
            if (load_c) begin
                // DPI reads in the clocked block: once per beat, in cycle order
                for (w = 0; w < IN_WORDS; w = w + 1) begin
                    if (in_pos_q + w < in_total_q) begin
                        s_tdata_q[64*w +: 64] <= cov_dma_in_word(in_pos_q + w);
                        s_tkeep_q[8*w +: 8] <= 8'hFF;
                    end else begin
                        s_tdata_q[64*w +: 64] <= 64'd0;
                        s_tkeep_q[8*w +: 8] <= 8'h00;
                    end
                end
                s_tlast_q <= (in_pos_q + IN_WORDS >= in_total_q);
                s_tvalid_q <= 1'b1;
                in_pos_q <= in_pos_q + IN_WORDS;
            end else if (take_c) begin
                s_tvalid_q <= 1'b0;
                s_tlast_q <= 1'b0;
            end
        end
    end

    // ------------------------------------------------------------ output DMA
    integer m;
    always @(posedge clk) begin
        if (rst || arm_c) begin
            dma_out_beats <= 32'd0;
            dma_out_last <= 1'b0;
        end else if (m_tvalid && m_tready_q) begin
            for (m = 0; m < OUT_WORDS; m = m + 1) begin
                if (m_tkeep[8*m]) begin
                    cov_dma_out_word(dma_out_beats * OUT_WORDS + m, m_tdata[64*m +: 64]);
                end
            end
            dma_out_beats <= dma_out_beats + 32'd1;
            if (m_tlast) dma_out_last <= 1'b1;
        end
    end
endmodule
`default_nettype wire
