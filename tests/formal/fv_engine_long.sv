// Engine-level formal wrapper of rtl/cov_engine.v: the long input (engine 2.0, LANES 1,
// MAX_N 2, MAX_STATE 13, OUT_WORDS 1, IN_WORDS 4; fp_mul / fp_add replaced by
// fp_standin.v). The smallest job keeps the input short enough for a BMC: n = 1, N = 13,
// a packed stream with one dv column (DV_COLS = one free column | PACKED), shared or
// per-feature Padd (free): EXPECT = 13 N + 6 + 18 + 9 = 202 words, 51 beats of 4.
// A host model programs it over AXI4-Lite, starts it and streams L > 202 words (L free,
// 203 .. 202 + MAXX), 4 words a beat, the last beat partial with tkeep on its kept words
// (the kept words first) and tlast on it; the data are free, tvalid gaps free within the
// task's budget (IGAPS), m_axis_tready free. Both kinds of long input are reached: the
// beat holding word 202 holds more words (L = 203, 204), or the expected words end with
// a beat that has no tlast.
// Reset in the first cycle only. engine_long.sby cuts the FP datapath (data RAMs, lane
// array: free values), which the control and port properties do not depend on.
// Checked at the ports:
//   a_take      while the host streams, s_axis_tready is high (the surplus words are
//               consumed and discarded: never a hang)
//   a_long_rdy  s_axis_tready (a register) low in the cycle after the tlast handshake
//   a_long      in the second cycle after it irq (DONE) is high, busy and tready low
//   a_code      STATUS read after it: ERR_CODE = 5 (INPUT_LONG), BUSY 0, DONE 1
//   a_count     IN_COUNT read after that: all L words were consumed
//   a_noout     no output beat, ever, for the failed job
//   a_idle      s_axis_tready only while a job runs (busy)
module fv_engine_long #(
  parameter integer MAXX = 6,          // most surplus words tried
  parameter integer IGAPS = -1         // the most tvalid gap cycles, placed freely; -1: no
                                       // limit, 0: a beat in every cycle
) (
  input wire         clk,
  input wire         rst,
  input wire         tvalid_free,
  input wire [255:0] tdata_free,
  input wire         m_ready_free
);
  localparam integer EXPECT = 202;
  localparam integer E_LANES      = 1;
  localparam integer E_OUT_WORDS  = 1;
  localparam integer E_IN_WORDS   = 4;
  localparam integer E_RESET_ONCE = 1;
  reg  [11:0] awaddr, araddr;
  reg  [31:0] wdata;
  reg         awvalid, wvalid, arvalid;
  reg         s_tvalid, s_tlast;
  reg  [31:0] s_tkeep;
  wire [255:0] s_tdata = tdata_free;
  wire        m_ready = m_ready_free;
  wire        bready = 1'b1, rready = 1'b1;
  `include "fv_engine_env.svh"

  (* anyconst *) reg       cfg_pf;      // per-feature Padd
  (* anyconst *) reg [3:0] col;         // the one dv column sent
  (* anyconst *) reg [3:0] extra;       // surplus words, tlast on the last
  always @* assume ((col <= 4'd12) && (extra >= 4'd1) && (extra <= MAXX));
  wire [8:0] len = EXPECT[8:0] + {5'd0, extra};

  // host: 5 register writes (N_FEAT, N_STATE, PADD_MODE, DV_COLS, CTRL = START), the
  // stream, then the STATUS and IN_COUNT reads
  localparam [2:0] H_CFG = 3'd0, H_STREAM = 3'd1, H_WAIT = 3'd2, H_READ = 3'd3,
                   H_READ2 = 3'd4, H_DONE = 3'd5;
  reg [2:0] hs;
  reg [2:0] wi;          // write index
  reg [8:0] sent;        // words sent
  wire [8:0] left = len - sent;
  // the environment's budget (fv_budget.sv): i_gap, a gap it allows
  wire       i_gap;
  fv_budget #(.BUDGET(IGAPS)) u_igaps (.clk(clk), .rst(rst), .hold_free(!tvalid_free),
                                       .at(hs == H_STREAM), .hold(i_gap));
  always @* begin
    case (wi)
      3'd0: begin awaddr = 12'h010; wdata = 32'd1; end
      3'd1: begin awaddr = 12'h014; wdata = 32'd13; end
      3'd2: begin awaddr = 12'h018; wdata = {31'd0, cfg_pf}; end
      3'd3: begin awaddr = 12'h01C; wdata = 32'h8000 | (32'd1 << col); end
      default: begin awaddr = 12'h000; wdata = 32'd1; end
    endcase
    awvalid  = (hs == H_CFG) && !bvalid && !rst;
    wvalid   = awvalid;
    araddr   = (hs == H_READ) ? 12'h004 : 12'h038;
    arvalid  = ((hs == H_READ) || (hs == H_READ2)) && !rst;
    s_tvalid = (hs == H_STREAM) && !i_gap && !rst;
    s_tlast  = (left <= 9'd4);
    s_tkeep  = (left >= 9'd4) ? 32'hFFFF_FFFF : (left == 9'd3) ? 32'h00FF_FFFF :
               (left == 9'd2) ? 32'h0000_FFFF : 32'h0000_00FF;
  end
  wire r_fire  = arvalid && arready;
  always @(posedge clk) begin
    if (rst) begin
      hs <= H_CFG;
      wi <= 3'd0;
      sent <= 9'd0;
    end else begin
      case (hs)
        H_CFG: if (w_fire) begin
          wi <= wi + 3'd1;
          if (wi == 3'd4) hs <= H_STREAM;
        end
        H_STREAM: if (in_fire) begin
          sent <= s_tlast ? len : sent + 9'd4;
          if (s_tlast) hs <= H_WAIT;
        end
        H_WAIT: hs <= H_READ;      // the registered tlast beat is checked here
        H_READ: if (r_fire) hs <= H_READ2;
        H_READ2: if (r_fire) hs <= H_DONE;
        default: ;
      endcase
    end
  end

  // which read the response in flight answers (bready / rready are always high)
  reg r_is_status;
  always @(posedge clk) if (r_fire) r_is_status <= (hs == H_READ);

  // Each check sets a sticky flag when it is violated and the flags are asserted in
  // every cycle: the .sby file may then skip the solver calls of the first cycles (no
  // job can end before them) and a violation in any earlier cycle is still seen.
  reg v_take, v_long_rdy, v_long, v_code, v_count, v_noout, v_idle;
  reg hs_was_stream = 1'b0;
  always @(posedge clk) hs_was_stream <= (hs == H_STREAM);
  always @(posedge clk) begin
    if (rst) begin
      {v_take, v_long_rdy, v_long, v_code, v_count, v_noout, v_idle} <= 7'd0;
    end else if (chk) begin
      if ((hs == H_STREAM) && hs_was_stream && !(s_tready && busy)) v_take <= 1'b1;
      if ((hs == H_WAIT) && s_tready) v_long_rdy <= 1'b1;
      if ((hs == H_READ) && !(irq && !busy && !s_tready)) v_long <= 1'b1;
      if (rvalid && r_is_status && (hs != H_CFG) &&
          !((rdata[15:8] == 8'd5) && (rdata[1:0] == 2'b10) && rdata[2])) v_code <= 1'b1;
      if (rvalid && !r_is_status && (hs == H_DONE) && (rdata != {23'd0, len})) v_count <= 1'b1;
      if (m_tvalid) v_noout <= 1'b1;
      if (!busy && s_tready) v_idle <= 1'b1;
    end
  end
  always @* begin
    if (f_past) a_take: assert (!v_take);
    if (f_past) a_long_rdy: assert (!v_long_rdy);
    if (f_past) a_long: assert (!v_long);
    if (f_past) a_code: assert (!v_code);
    if (f_past) a_count: assert (!v_count);
    if (f_past) a_noout: assert (!v_noout);
    if (f_past) a_idle: assert (!v_idle);
  end
endmodule
