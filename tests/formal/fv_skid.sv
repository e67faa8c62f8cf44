// Formal wrapper of rtl/cov_engine_skid.v (the m_axis register slice).
// The slice is instantiated unchanged; this file only adds assumptions on the
// upstream side and assertions on what the slice shows at its ports.
//   a_hold      while m_valid && !m_ready: m_valid stays high, m_data holds
//   a_count     words in - words out is 0, 1 or 2 and m_valid == (it is not 0)
//   a_order     every word leaves in order with its value (a 2-entry reference FIFO)
//   a_ready     the slice never stalls its input while its output drains every cycle
module fv_skid #(
  parameter integer WIDTH = 8
) (
  input wire             clk,
  input wire             rst,
  input wire [WIDTH-1:0] s_data_i,
  input wire             s_valid_i,
  input wire             m_ready_i
);
  wire             s_ready_o, m_valid_o;
  wire [WIDTH-1:0] m_data_o;

  cov_engine_skid #(.WIDTH(WIDTH)) dut (
    .clk (clk), .rst (rst),
    .s_data_i (s_data_i), .s_valid_i (s_valid_i), .s_ready_o (s_ready_o),
    .m_data_o (m_data_o), .m_valid_o (m_valid_o), .m_ready_i (m_ready_i)
  );

  // internal taps, connected by the .sby script after flattening (lemmas only)
  (* keep *) wire             h_m_valid, h_t_valid;
  (* keep *) wire [WIDTH-1:0] h_t_data;

  reg f_past = 1'b0;
  always @(posedge clk) f_past <= 1'b1;
  initial assume (rst);

  wire in_fire  = s_valid_i && s_ready_o;
  wire out_fire = m_valid_o && m_ready_i;

  // reference FIFO of the words accepted and not yet handed over
  reg [1:0]       occ;
  reg [WIDTH-1:0] ref0, ref1;   // ref0 = next word out
  always @(posedge clk) begin
    if (rst) begin
      occ <= 2'd0;
    end else begin
      occ <= occ + {1'b0, in_fire} - {1'b0, out_fire};
      case ({in_fire, out_fire})
        2'b10: if (occ == 2'd0) ref0 <= s_data_i; else ref1 <= s_data_i;
        2'b01: ref0 <= ref1;
        2'b11: if (occ == 2'd1) ref0 <= s_data_i; else begin ref0 <= ref1; ref1 <= s_data_i; end
        default: ;
      endcase
    end
  end

  always @(posedge clk) begin
    if (f_past && !$past(rst) && !rst) begin
      if ($past(m_valid_o && !m_ready_i)) begin
        a_hold: assert (m_valid_o && (m_data_o == $past(m_data_o)));
      end
      // drained every cycle, it stays ready (one word a cycle)
      if ($past(m_ready_i) && $past(m_ready_i, 2) && $past(!rst, 2)) begin
        a_ready: assert (s_ready_o);
      end
    end
    if (!rst && f_past) begin
      a_count: assert ((occ <= 2'd2) && (m_valid_o == (occ != 2'd0)));
      // induction lemma on the slice's state (tapped by skid.sby): the port
      // properties alone hold but do not close k-induction
      l_occ: assert (occ == {1'b0, h_m_valid} + {1'b0, h_t_valid});
      if (h_t_valid) l_tmp: assert (!s_ready_o && (h_t_data == ref1));
      if (m_valid_o) begin
        a_order: assert (m_data_o == ref0);
      end
    end
  end
endmodule
