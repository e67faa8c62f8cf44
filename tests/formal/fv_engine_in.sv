// Engine-level formal wrapper of rtl/cov_engine.v (engine 2.0: LANES 1, MAX_N 2,
// MAX_STATE 13, OUT_WORDS 1, IN_WORDS 1 with s_axis_tkeep all ones; fp_mul / fp_add
// replaced by fp_standin.v). A host model programs a job
// over AXI4-Lite (n = 1 or 2, shared or per-feature Padd, both free), starts it and
// streams L words with tlast on the last one (L free, fewer than the job needs: a short
// input); tvalid gaps and the data are free, m_axis_tready is free. Checked at the ports:
//   a_take    while the host streams, s_axis_tready is high (no word waits: no hang)
//   a_short   s_axis_tready (a register) low from the cycle after the early tlast; the
//             registered beat is checked in the next cycle, so in the second cycle
//             after the tlast handshake irq (DONE) is high, busy and tready low
//   (a short input of at most 24 words never completes feature record 0, so no L group
//   starts during it; a_noout also covers the output held until the input's end)
//   a_code    STATUS read after it: ERR_CODE = 4 (INPUT_SHORT), BUSY 0, DONE 1
//   a_noout   no output beat, ever, for the failed job
//   a_idle    s_axis_tready only while a job runs (busy)
module fv_engine_in #(
  parameter integer MAXL = 8           // longest short input tried
) (
  input wire        clk,
  input wire        rst,
  input wire        tvalid_free,
  input wire [63:0] tdata_free,
  input wire        m_ready_free
);
  localparam integer E_LANES      = 1;
  localparam integer E_OUT_WORDS  = 1;
  localparam integer E_IN_WORDS   = 1;
  localparam integer E_RESET_ONCE = 0;     // rst free after the first cycle
  reg  [11:0] awaddr, araddr;
  reg  [31:0] wdata;
  reg         awvalid, wvalid, arvalid;
  reg         s_tvalid, s_tlast;
  wire [63:0] s_tdata = tdata_free;
  wire [7:0]  s_tkeep = 8'hFF;
  wire        m_ready = m_ready_free;
  wire        bready = 1'b1, rready = 1'b1;
  `include "fv_engine_env.svh"

  (* anyconst *) reg       cfg_two;     // n = 2 (else 1)
  (* anyconst *) reg       cfg_pf;      // per-feature Padd
  (* anyconst *) reg [4:0] len;         // words sent, tlast on the last
  always @* assume ((len >= 1) && (len <= MAXL));

  // host: 4 register writes (N_FEAT, N_STATE, PADD_MODE, CTRL = START), the stream,
  // then one STATUS read
  localparam [2:0] H_CFG = 3'd0, H_STREAM = 3'd1, H_WAIT = 3'd2, H_READ = 3'd3, H_DONE = 3'd4;
  reg [2:0] hs;
  reg [2:0] wi;          // write index
  reg [4:0] sent;
  reg       failed;      // the short job ended (the cycle after its tlast)
  always @* begin
    case (wi)
      3'd0: begin awaddr = 12'h010; wdata = cfg_two ? 32'd2 : 32'd1; end
      3'd1: begin awaddr = 12'h014; wdata = 32'd13; end
      3'd2: begin awaddr = 12'h018; wdata = {31'd0, cfg_pf}; end
      default: begin awaddr = 12'h000; wdata = 32'd1; end
    endcase
    awvalid  = (hs == H_CFG) && !bvalid && !rst;
    wvalid   = awvalid;
    araddr   = 12'h004;
    arvalid  = (hs == H_READ) && !rst;
    s_tvalid = (hs == H_STREAM) && tvalid_free && !rst;
    s_tlast  = (sent == len - 5'd1);
  end
  always @(posedge clk) begin
    if (rst) begin
      hs <= H_CFG;
      wi <= 3'd0;
      sent <= 5'd0;
    end else begin
      case (hs)
        H_CFG: if (w_fire) begin
          wi <= wi + 3'd1;
          if (wi == 3'd3) hs <= H_STREAM;
        end
        H_STREAM: if (in_fire) begin
          sent <= sent + 5'd1;
          if (s_tlast) hs <= H_WAIT;
        end
        H_WAIT: hs <= H_READ;      // the registered tlast beat is checked here
        H_READ: if (arvalid && arready) hs <= H_DONE;
        default: ;
      endcase
    end
  end

  reg ever_out;
  always @(posedge clk) begin
    if (rst) ever_out <= 1'b0;
    else if (m_tvalid) ever_out <= 1'b1;
  end

  always @(posedge clk) begin
    if (chk) begin
      // START accepted: from the next cycle on every word is taken at once
      if ((hs == H_STREAM) && $past(hs == H_STREAM)) a_take: assert (s_tready && busy);
      if (hs == H_WAIT) a_short_rdy: assert (!s_tready);
      if (hs == H_READ) a_short: assert (irq && !busy && !s_tready);
      if (rvalid && (hs == H_DONE))
        a_code: assert ((rdata[15:8] == 8'd4) && (rdata[1:0] == 2'b10) && rdata[2]);
      a_noout: assert (!m_tvalid);
      if (!busy) a_idle: assert (!s_tready);
    end
  end
endmodule
