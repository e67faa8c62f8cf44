// Engine-level formal wrapper of rtl/cov_engine.v: one whole, correct job (engine 2.0,
// MAX_N 2, MAX_STATE 13, IN_WORDS 4; fp_mul / fp_add replaced by fp_standin.v; LANES,
// OUT_WORDS from the .sby task). The smallest job: n = 1, N = 13, a packed stream with
// the dv columns DV_COLS = COLS (PACKED), shared or per-feature Padd (free):
// 13 N + 6 K + 18 + 9 input words, EXPECT_OUT = 6 n N + 18 n (n - 1) + 21 n = 99 result
// words. A host model programs it over AXI4-Lite, starts it and streams exactly the
// expected words (4 a beat, tkeep on the kept words of the partial last beat, tlast on
// it), with free data, tvalid gaps and m_axis_tready stalls free within the task's
// budgets (IGAPS, OSTALLS: at most that many cycles, placed freely). Reset in the first
// cycle only; engine_job.sby cuts the FP datapath (data RAMs, lane array: free values;
// the tile buffer's descriptor RAM stays). Checked at the ports:
//   a_beats    never more than NB = ceil(99 / OUT_WORDS) output beats
//   a_last     tlast exactly on beat NB - 1 (the last), on no other
//   a_keep     tkeep all ones on every beat but the last; on the last the low
//              99 - (NB - 1) OUT_WORDS words
//   a_after    no output beat after the tlast beat (tvalid low until the next job)
//   a_hold     while tvalid && !tready, tdata / tkeep / tlast hold and tvalid stays high
//   a_done     DONE (irq) and BUSY low only after the tlast handshake (the job reports
//              done only after its last result has left); DONE in the cycle after it
//   a_noerr    no input error on the correct packet (irq never before the output)
//   a_count    OUT_COUNT read after the job: 99 (every result word counted once)
//   a_compute  COMPUTE_LO read after it (tasks with COMPUTE >= 0, no stalls): the
//              cycle model's COMPUTE (from the .sby task, the formula in test_formal.py)
//   a_bound    the job finishes in a bounded time: BUSY cycles, not counting the
//              cycles the environment stalls (an input gap: tready && !tvalid; output
//              back-pressure: tvalid && !tready), are at most BOUND (from the .sby task,
//              the formula is in test_formal.py)
module fv_engine_job #(
  parameter integer LANES     = 6,
  parameter integer OUT_WORDS = 4,
  parameter integer COLS      = 3,           // DV_COLS (K = popcount) of the job
  parameter integer BOUND     = 200,
  parameter integer COMPUTE   = -1,          // the COMPUTE counter of the job; -1: not read
  // the environment's budget (fv_budget.sv): the most cycles in which the host holds
  // back an input beat (an input gap: tvalid low while it streams) and in which the sink
  // stalls a beat (tvalid && !tready), placed freely; -1: no limit. Once a budget is
  // spent the host sends a beat in every cycle / the sink takes every beat.
  parameter integer IGAPS     = -1,
  parameter integer OSTALLS   = -1,
  // or one burst: the host holds back the input for IBURST cycles and the sink stalls
  // the output for OBURST cycles in a row (0: none), from cycle IB_AT / OB_AT on (-1:
  // a free cycle); a burst's cycles are not taken from the budgets above (the tasks
  // with a burst give them 0)
  parameter integer IBURST    = 0,
  parameter integer OBURST    = 0,
  parameter integer IB_AT     = -1,          // the bursts' first cycle; -1: free
  parameter integer OB_AT     = -1
) (
  input wire         clk,
  input wire         rst,
  input wire         tvalid_free,
  input wire [255:0] tdata_free,
  input wire         m_ready_free
);
  localparam integer K       = ((COLS >> 0) & 1) + ((COLS >> 1) & 1) + ((COLS >> 2) & 1) +
                               ((COLS >> 3) & 1) + ((COLS >> 4) & 1) + ((COLS >> 5) & 1) +
                               ((COLS >> 6) & 1) + ((COLS >> 7) & 1) + ((COLS >> 8) & 1) +
                               ((COLS >> 9) & 1) + ((COLS >> 10) & 1) + ((COLS >> 11) & 1) +
                               ((COLS >> 12) & 1);
  localparam integer E_IN    = 13 * 13 + 6 * K + 18 + 9;
  localparam integer E_OUT   = 6 * 13 + 21;
  localparam integer NB      = (E_OUT + OUT_WORDS - 1) / OUT_WORDS;
  localparam integer LASTW   = E_OUT - (NB - 1) * OUT_WORDS;   // words of the last beat
  localparam integer OWB     = OUT_WORDS * 8;

  localparam integer E_LANES      = LANES;
  localparam integer E_OUT_WORDS  = OUT_WORDS;
  localparam integer E_IN_WORDS   = 4;
  localparam integer E_RESET_ONCE = 1;
  reg  [11:0] awaddr, araddr;
  reg  [31:0] wdata;
  reg         awvalid, wvalid, arvalid;
  reg         s_tvalid, s_tlast;
  reg  [31:0] s_tkeep;
  wire [255:0] s_tdata = tdata_free;
  wire        i_gap, o_stall;
  (* anyconst *) reg [8:0] ib_free, ob_free;
  wire [8:0]  ib_at = (IB_AT < 0) ? ib_free : IB_AT[8:0];   // the bursts' first cycles
  wire [8:0]  ob_at = (OB_AT < 0) ? ob_free : OB_AT[8:0];
  reg  [8:0]  cyc;                         // cycles since reset
  wire        i_burst = (IBURST > 0) && (cyc >= ib_at) && (cyc < ib_at + IBURST);
  wire        o_burst = (OBURST > 0) && (cyc >= ob_at) && (cyc < ob_at + OBURST);
  wire        m_ready = !o_stall && !o_burst;
  wire        bready = 1'b1, rready = 1'b1;
  `include "fv_engine_env.svh"

  (* anyconst *) reg cfg_pf;            // per-feature Padd

  // host: 5 register writes (N_FEAT, N_STATE, PADD_MODE, DV_COLS, CTRL = START), the
  // stream, then (after DONE) the OUT_COUNT read and (COMPUTE >= 0) the COMPUTE_LO read
  localparam [2:0] H_CFG = 3'd0, H_STREAM = 3'd1, H_WAIT = 3'd2, H_READ = 3'd3,
                   H_DONE = 3'd4, H_READC = 3'd5;
  reg [2:0] hs;
  reg [2:0] wi;
  reg [8:0] sent;
  wire [8:0] left = E_IN[8:0] - sent;
  // the environment's budgets (fv_budget.sv): i_gap / o_stall, a gap / stall they allow
  fv_budget #(.BUDGET(IGAPS)) u_igaps (.clk(clk), .rst(rst), .hold_free(!tvalid_free),
                                       .at(hs == H_STREAM), .hold(i_gap));
  fv_budget #(.BUDGET(OSTALLS)) u_ostalls (.clk(clk), .rst(rst), .hold_free(!m_ready_free),
                                           .at(m_tvalid), .hold(o_stall));
  always @* begin
    case (wi)
      3'd0: begin awaddr = 12'h010; wdata = 32'd1; end
      3'd1: begin awaddr = 12'h014; wdata = 32'd13; end
      3'd2: begin awaddr = 12'h018; wdata = {31'd0, cfg_pf}; end
      3'd3: begin awaddr = 12'h01C; wdata = 32'h8000 | COLS; end
      default: begin awaddr = 12'h000; wdata = 32'd1; end
    endcase
    awvalid  = (hs == H_CFG) && !bvalid && !rst;
    wvalid   = awvalid;
    araddr   = (hs == H_READC) ? 12'h028 : 12'h03C;
    arvalid  = ((hs == H_READ) || (hs == H_READC)) && !rst;
    s_tvalid = (hs == H_STREAM) && !i_gap && !i_burst && !rst;
    s_tlast  = (left <= 9'd4);
    s_tkeep  = (left >= 9'd4) ? 32'hFFFF_FFFF : (left == 9'd3) ? 32'h00FF_FFFF :
               (left == 9'd2) ? 32'h0000_FFFF : 32'h0000_00FF;
  end
  wire m_fire  = m_tvalid && m_ready;

  reg [7:0]  beats;       // output beats handed over
  reg        out_done;    // the tlast beat was handed over
  reg [9:0]  act;         // busy cycles the environment did not stall
  reg [1:0]  resps;       // read responses seen (the host reads only after DONE)
  always @(posedge clk) begin
    if (rst) begin
      hs <= H_CFG;
      wi <= 3'd0;
      sent <= 9'd0;
      beats <= 8'd0;
      out_done <= 1'b0;
      act <= 10'd0;
      resps <= 2'd0;
      cyc <= 9'd0;
    end else begin
      if (cyc != 9'h1FF) cyc <= cyc + 9'd1;
      case (hs)
        H_CFG: if (w_fire) begin
          wi <= wi + 3'd1;
          if (wi == 3'd4) hs <= H_STREAM;
        end
        H_STREAM: if (in_fire) begin
          sent <= s_tlast ? E_IN[8:0] : sent + 9'd4;
          if (s_tlast) hs <= H_WAIT;
        end
        H_WAIT: if (irq) hs <= H_READ;
        H_READ: if (arvalid && arready) hs <= (COMPUTE >= 0) ? H_READC : H_DONE;
        H_READC: if (arvalid && arready) hs <= H_DONE;
        default: ;
      endcase
      if (rvalid && (resps != 2'd3)) resps <= resps + 2'd1;
      if (m_fire) beats <= beats + 8'd1;
      if (m_fire && m_tlast) out_done <= 1'b1;
      if (busy && !(s_tready && !s_tvalid) && !(m_tvalid && !m_ready) && (act != 10'h3FF))
        act <= act + 10'd1;
    end
  end

  wire [OWB-1:0] keep_last = {{(OWB - LASTW * 8){1'b0}}, {(LASTW * 8){1'b1}}};
  // Each check sets a sticky flag when it is violated and the flags are asserted in
  // every cycle: the .sby file skips the solver calls of the cycles before the job can
  // have ended, and a violation in any earlier cycle is still seen.
  reg                 seen_busy;
  reg                 p_stall, p_fire_last;
  reg [OUT_WORDS*64-1:0] p_data;
  reg [OWB-1:0]       p_keep;
  reg                 p_last;
  reg v_beats, v_last, v_keep, v_after, v_hold, v_done, v_done_now, v_noerr, v_count, v_compute,
      v_bound;
  always @(posedge clk) begin
    p_stall     <= m_tvalid && !m_ready;
    p_fire_last <= m_fire && m_tlast;
    p_data      <= m_tdata;
    p_keep      <= m_tkeep;
    p_last      <= m_tlast;
    if (rst) begin
      seen_busy <= 1'b0;
      {v_beats, v_last, v_keep, v_after, v_hold, v_done, v_done_now, v_noerr, v_count,
       v_compute, v_bound} <= 11'd0;
    end else begin
      if (busy) seen_busy <= 1'b1;
      if (chk) begin
        if (m_tvalid && !(beats < NB)) v_beats <= 1'b1;
        if (m_tvalid && (m_tlast != (beats == NB - 1))) v_last <= 1'b1;
        if (m_tvalid && (m_tkeep != ((beats == NB - 1) ? keep_last : {OWB{1'b1}})))
          v_keep <= 1'b1;
        if (out_done && m_tvalid) v_after <= 1'b1;
        if (p_stall && !(m_tvalid && (m_tdata == p_data) && (m_tkeep == p_keep) &&
                         (m_tlast == p_last))) v_hold <= 1'b1;
        if ((irq || (seen_busy && !busy)) && !out_done) v_done <= 1'b1;
        if (p_fire_last && !(irq && !busy)) v_done_now <= 1'b1;
        if ((hs == H_STREAM) && irq) v_noerr <= 1'b1;
        if (rvalid && (resps == 2'd0) && (rdata != E_OUT)) v_count <= 1'b1;
        if (rvalid && (resps == 2'd1) && (rdata != COMPUTE)) v_compute <= 1'b1;
        if (act > BOUND) v_bound <= 1'b1;
      end
    end
  end
  always @* begin
    if (f_past) a_beats: assert (!v_beats);
    if (f_past) a_last: assert (!v_last);
    if (f_past) a_keep: assert (!v_keep);
    if (f_past) a_after: assert (!v_after);
    if (f_past) a_hold: assert (!v_hold);
    if (f_past) a_done: assert (!v_done);
    if (f_past) a_done_now: assert (!v_done_now);
    if (f_past) a_noerr: assert (!v_noerr);
    if (f_past) a_count: assert (!v_count);
    if (f_past) a_compute: assert (!v_compute);
    if (f_past) a_bound: assert (!v_bound);
  end
endmodule
