`default_nettype none
// cov_engine_skid: AXI4-Stream register slice (skid buffer) on a WIDTH-bit
// payload, as verilog-axis axis_register REG_TYPE = 2: m_valid, m_data and
// s_ready all come straight from flip-flops; a second (temporary) register
// takes the word that arrives in the cycle the output stalls, so the slice
// runs at one word per cycle and never drops or duplicates a word.
module cov_engine_skid #(
  parameter integer WIDTH = 64
) (
  input  wire             clk,
  input  wire             rst,      // synchronous: empties the slice

  input  wire [WIDTH-1:0] s_data_i,
  input  wire             s_valid_i,
  output wire             s_ready_o,

  output wire [WIDTH-1:0] m_data_o,
  output wire             m_valid_o,
  input  wire             m_ready_i
);

  generate
    if (WIDTH < 1) begin : g_bad
      $error("cov_engine_skid: WIDTH must be at least 1");
    end
  endgenerate

  reg [WIDTH-1:0] m_data_q, t_data_q;
  reg             m_valid_q, t_valid_q, s_ready_q;

  // ready next cycle: the output drains, or the temporary register stays free
  wire s_ready_d = m_ready_i || (!t_valid_q && (!m_valid_q || !s_valid_i));
  wire to_out    = s_ready_q && (m_ready_i || !m_valid_q);  // input -> output
  wire to_tmp    = s_ready_q && !(m_ready_i || !m_valid_q); // input -> temporary
  wire tmp_out   = !s_ready_q && m_ready_i;                 // temporary -> output

  always @(posedge clk) begin
    if (rst) begin
      m_valid_q <= 1'b0;
      t_valid_q <= 1'b0;
      s_ready_q <= 1'b0;
    end else begin
      s_ready_q <= s_ready_d;
      if (to_out) begin
        m_valid_q <= s_valid_i;
      end else if (to_tmp) begin
        t_valid_q <= s_valid_i;
      end else if (tmp_out) begin
        m_valid_q <= t_valid_q;
        t_valid_q <= 1'b0;
      end
    end
  end

  always @(posedge clk) begin
    if (to_out) m_data_q <= s_data_i;
    else if (tmp_out) m_data_q <= t_data_q;
    if (to_tmp) t_data_q <= s_data_i;
  end

  assign s_ready_o = s_ready_q;
  assign m_valid_o = m_valid_q;
  assign m_data_o  = m_data_q;

endmodule
`default_nettype wire
