`default_nettype none
// Simulation-only harness around cov_engine: a DMA-like stream gearbox.
//
// Not part of the hardware design. It stands where a DMA engine would be on the
// FPGA: it feeds the engine's input stream one IN_WORDS-word beat per cycle
// whenever s_axis_tready is high (the job's last beat partial, its unused words
// zero with tkeep 0), and accepts every output beat (m_axis_tready tied high),
// so the engine's counters are those of an ideal bus. What it changes is only
// how the cocotb driver talks to it: in chunks of IN_CHUNK / OUT_CHUNK words
// (one wide VPI write or read per chunk) instead of one Python wake-up per beat.
//
// Input: the driver writes in_hold (word 0 in bits [63:0]), in_hold_words and
// in_hold_last, then flips in_hold_toggle. When the word being streamed is the
// last one of the current chunk (or nothing is being streamed), the harness moves
// the held chunk into its shift register and flips in_taken_toggle: the driver may
// then write the next chunk. No bubble between chunks.
//
// Output: beats are packed densely into out_chunk (beat b in bits
// [64*OUT_WORDS*b +: 64*OUT_WORDS]); when OUT_CHUNK/OUT_WORDS beats are in, or the
// beat with tlast arrived, out_chunk, out_chunk_beats and out_chunk_last are
// updated and out_toggle flips. The simulator does not advance while the Python
// driver handles a change, so it reads every chunk before the next one is formed.
module cov_sim_harness #(
    parameter integer LANES = 36,
    parameter integer MAX_N = 64,
    parameter integer MAX_STATE = 613,
    parameter integer OUT_WORDS = 4,
    parameter integer IN_WORDS = 1,
    parameter integer OFIFO_WORDS = 512,
    parameter integer IN_CHUNK = 64,    // input words per chunk (a multiple of IN_WORDS)
    parameter integer OUT_BEATS = 64    // output beats per chunk
) (
    input  wire        clk,
    input  wire        rst,
    // AXI4-Lite, passed straight to the engine
    input  wire [11:0] s_axil_awaddr,
    input  wire [2:0]  s_axil_awprot,
    input  wire        s_axil_awvalid,
    output wire        s_axil_awready,
    input  wire [31:0] s_axil_wdata,
    input  wire [3:0]  s_axil_wstrb,
    input  wire        s_axil_wvalid,
    output wire        s_axil_wready,
    output wire [1:0]  s_axil_bresp,
    output wire        s_axil_bvalid,
    input  wire        s_axil_bready,
    input  wire [11:0] s_axil_araddr,
    input  wire [2:0]  s_axil_arprot,
    input  wire        s_axil_arvalid,
    output wire        s_axil_arready,
    output wire [31:0] s_axil_rdata,
    output wire [1:0]  s_axil_rresp,
    output wire        s_axil_rvalid,
    input  wire        s_axil_rready,
    output wire        irq,
    output wire        busy,
    // input chunks
    input  wire [64*IN_CHUNK-1:0] in_hold,
    input  wire [15:0]            in_hold_words,
    input  wire                   in_hold_last,
    input  wire                   in_hold_toggle,
    output reg                    in_taken_toggle,
    output reg  [31:0]            in_words_sent,
    // output chunks
    output reg  [64*OUT_WORDS*OUT_BEATS-1:0] out_chunk,
    output reg  [15:0]                       out_chunk_beats,
    output reg                               out_chunk_last,
    output reg                               out_toggle,
    output reg  [31:0]                       out_beats_seen
);
    localparam integer BW = 64 * OUT_WORDS;

    wire [64*IN_WORDS-1:0] s_axis_tdata;
    wire [8*IN_WORDS-1:0]  s_axis_tkeep;
    wire        s_axis_tvalid;
    wire        s_axis_tready;
    wire        s_axis_tlast;
    wire [BW-1:0]          m_axis_tdata;
    wire [8*OUT_WORDS-1:0] m_axis_tkeep;
    wire                   m_axis_tvalid;
    wire                   m_axis_tlast;

    cov_engine #(
        .LANES(LANES), .MAX_N(MAX_N), .MAX_STATE(MAX_STATE),
        .OUT_WORDS(OUT_WORDS), .IN_WORDS(IN_WORDS), .OFIFO_WORDS(OFIFO_WORDS)
    ) engine (
        .clk(clk), .rst(rst),
        .s_axil_awaddr(s_axil_awaddr), .s_axil_awprot(s_axil_awprot),
        .s_axil_awvalid(s_axil_awvalid), .s_axil_awready(s_axil_awready),
        .s_axil_wdata(s_axil_wdata), .s_axil_wstrb(s_axil_wstrb),
        .s_axil_wvalid(s_axil_wvalid), .s_axil_wready(s_axil_wready),
        .s_axil_bresp(s_axil_bresp), .s_axil_bvalid(s_axil_bvalid),
        .s_axil_bready(s_axil_bready),
        .s_axil_araddr(s_axil_araddr), .s_axil_arprot(s_axil_arprot),
        .s_axil_arvalid(s_axil_arvalid), .s_axil_arready(s_axil_arready),
        .s_axil_rdata(s_axil_rdata), .s_axil_rresp(s_axil_rresp),
        .s_axil_rvalid(s_axil_rvalid), .s_axil_rready(s_axil_rready),
        .s_axis_tdata(s_axis_tdata), .s_axis_tkeep(s_axis_tkeep),
        .s_axis_tvalid(s_axis_tvalid),
        .s_axis_tready(s_axis_tready), .s_axis_tlast(s_axis_tlast),
        .m_axis_tdata(m_axis_tdata), .m_axis_tkeep(m_axis_tkeep),
        .m_axis_tvalid(m_axis_tvalid), .m_axis_tready(1'b1), .m_axis_tlast(m_axis_tlast),
        .irq(irq), .busy(busy)
    );

    // ---------------------------------------------------------------- input
    reg [64*IN_CHUNK-1:0] cur;
    reg [15:0]            cur_words;  // words left in cur
    reg                   cur_last;
    reg                   seen_toggle;
    wire hold_full = (in_hold_toggle != seen_toggle);
    wire fire = s_axis_tvalid && s_axis_tready;
    wire cur_done = (cur_words == 16'd0) || (cur_words <= IN_WORDS && fire);
    wire [15:0] beat_words = (cur_words < IN_WORDS) ? cur_words : IN_WORDS;

    assign s_axis_tdata  = cur[64*IN_WORDS-1:0];
    assign s_axis_tvalid = (cur_words != 16'd0);
    assign s_axis_tlast  = cur_last && (cur_words <= IN_WORDS);
    genvar kw;
    generate
        for (kw = 0; kw < IN_WORDS; kw = kw + 1) begin : g_keep
            assign s_axis_tkeep[8*kw +: 8] = (kw < cur_words) ? 8'hFF : 8'h00;
        end
    endgenerate

    always @(posedge clk) begin
        if (rst) begin
            cur_words <= 16'd0;
            cur_last <= 1'b0;
            seen_toggle <= in_hold_toggle;
            in_taken_toggle <= 1'b0;
            in_words_sent <= 32'd0;
        end else begin
            if (fire) in_words_sent <= in_words_sent + {16'd0, beat_words};
            if (cur_done && hold_full) begin
                cur <= in_hold;
                cur_words <= in_hold_words;
                cur_last <= in_hold_last;
                seen_toggle <= in_hold_toggle;
                in_taken_toggle <= ~in_taken_toggle;
            end else if (fire) begin
                cur <= cur >> (64 * IN_WORDS);
                cur_words <= cur_words - beat_words;
            end
        end
    end

    // --------------------------------------------------------------- output
    reg [64*OUT_WORDS*OUT_BEATS-1:0] acc;
    reg [15:0] acc_beats;
    always @(posedge clk) begin
        if (rst) begin
            acc_beats <= 16'd0;
            out_chunk_beats <= 16'd0;
            out_chunk_last <= 1'b0;
            out_toggle <= 1'b0;
            out_beats_seen <= 32'd0;
        end else if (m_axis_tvalid) begin
            out_beats_seen <= out_beats_seen + 32'd1;
            if (m_axis_tlast || acc_beats == OUT_BEATS - 1) begin
                out_chunk <= acc;
                out_chunk[acc_beats*BW +: BW] <= m_axis_tdata;
                out_chunk_beats <= acc_beats + 16'd1;
                out_chunk_last <= m_axis_tlast;
                out_toggle <= ~out_toggle;
                acc_beats <= 16'd0;
            end else begin
                acc[acc_beats*BW +: BW] <= m_axis_tdata;
                acc_beats <= acc_beats + 16'd1;
            end
        end
    end
endmodule
`default_nettype wire
