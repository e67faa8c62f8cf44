// Engine-level formal wrapper of rtl/cov_engine.v: the AXI4-Stream output rule under
// back-pressure, for every input sequence (engine 2.0, MAX_N 2, MAX_STATE 13; LANES,
// OUT_WORDS, IN_WORDS from the .sby task; fp_mul / fp_add replaced by fp_standin.v).
// No host model: every input port is free in every cycle (AXI4-Lite requests and data,
// bready / rready, the input stream with its data, tkeep, tlast and gaps,
// m_axis_tready) and so is rst after the first cycle: any job, any register write, any
// error, any stall pattern. Checked at the ports (k-induction):
//   a_hold   while m_axis_tvalid && !m_axis_tready, in the next cycle m_axis_tvalid is
//            still high and tdata / tkeep / tlast hold -- unless the engine is reset in
//            that cycle: rst, or a CTRL write with SOFT_RESET or START (bits 1, 0)
//            accepted in the cycle before (the register file's one-cycle pulse). An
//            input error's flush of the result path (a short / long input, a non-zero
//            word in a skipped dv column) is not an exception: the lemmas show that the
//            output is empty then.
// Induction lemmas on the engine's state (tapped by engine_hold.sby after flattening):
//   l_in_empty     while the engine takes the input (S_INPUT / S_DISCARD) the skid
//                  buffer at the output is empty (the results computed during the input
//                  are held back until it has ended cleanly)
//   l_abort_empty  in the cycle of an input error's flush it is empty
module fv_engine_hold #(
  parameter integer LANES     = 1,
  parameter integer OUT_WORDS = 1,
  parameter integer IN_WORDS  = 4
) (
  input wire                   clk,
  input wire                   rst,
  input wire [11:0]            awaddr,
  input wire                   awvalid,
  input wire [31:0]            wdata,
  input wire                   wvalid,
  input wire                   bready,
  input wire [11:0]            araddr,
  input wire                   arvalid,
  input wire                   rready,
  input wire [IN_WORDS*64-1:0] s_tdata,
  input wire [IN_WORDS*8-1:0]  s_tkeep,
  input wire                   s_tvalid,
  input wire                   s_tlast,
  input wire                   m_ready
);
  localparam integer E_LANES      = LANES;
  localparam integer E_OUT_WORDS  = OUT_WORDS;
  localparam integer E_IN_WORDS   = IN_WORDS;
  localparam integer E_RESET_ONCE = 0;
  `include "fv_engine_env.svh"

  // internal taps, connected by engine_hold.sby after flattening (lemmas only)
  (* keep *) wire [1:0] h_state;
  (* keep *) wire       h_m_valid, h_t_valid, h_abort;
  localparam [1:0] S_INPUT = 2'd1, S_DISCARD = 2'd2;   // rtl/cov_engine.v's encoding

  // a CTRL write with START or SOFT_RESET: the engine resets its output path in the
  // next cycle (the register file registers the pulse)
  wire ctrl_reset = awvalid && wvalid && awready && ({awaddr[11:2], 2'b00} == 12'h000) &&
                    (wdata[1:0] != 2'b00);
  reg  ctrl_reset_q = 1'b0;
  reg  p_stall = 1'b0;
  reg  [E_OUT_WORDS*64-1:0] p_data;
  reg  [E_OUT_WORDS*8-1:0]  p_keep;
  reg  p_last;
  always @(posedge clk) begin
    ctrl_reset_q <= ctrl_reset;
    p_stall      <= m_tvalid && !m_ready && !rst && !ctrl_reset_q;
    p_data       <= m_tdata;
    p_keep       <= m_tkeep;
    p_last       <= m_tlast;
  end

  always @* begin
    if (f_past && p_stall)
      a_hold: assert (m_tvalid && (m_tdata == p_data) && (m_tkeep == p_keep) &&
                      (m_tlast == p_last));
    if (f_past && ((h_state == S_INPUT) || (h_state == S_DISCARD)))
      l_in_empty: assert (!h_m_valid && !h_t_valid);
    if (f_past && h_abort) l_abort_empty: assert (!h_m_valid && !h_t_valid);
  end
endmodule
