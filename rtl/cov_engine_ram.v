`default_nettype none
// cov_engine_ram: simple dual-port RAM, one write port, one registered read
// port with a read enable (read data one cycle after the address when re_i is
// high; held while re_i is low; a read of the address being written in the same
// cycle returns the old word). OUT_REG = 1 adds the RAM's output register
// (DP16KD REGMODE OUTREG, RAMB DOB_REG): read data two cycles after the
// address, advancing on re_i as well. Maps to block RAM or LUT RAM.
// NO_RW_CHECK = 1: the user never uses the data of a read of the address being
// written in the same cycle, so synthesis may leave the collision undefined (Yosys
// attribute no_rw_check): no write-delay registers and read bypass around the block
// RAM. Simulation still returns the old word.
module cov_engine_ram #(
  parameter integer WIDTH       = 64,
  parameter integer DEPTH       = 1024,
  parameter integer AW          = (DEPTH > 1) ? $clog2(DEPTH) : 1,
  parameter integer OUT_REG     = 0,
  parameter integer NO_RW_CHECK = 0
) (
  input  wire             clk,
  input  wire             we_i,
  input  wire [AW-1:0]    waddr_i,
  input  wire [WIDTH-1:0] wdata_i,
  input  wire             re_i,
  input  wire [AW-1:0]    raddr_i,
  output wire [WIDTH-1:0] rdata_o
);

  generate
    if ((OUT_REG != 0) && (OUT_REG != 1)) begin : g_bad
      $error("cov_engine_ram: OUT_REG must be 0 or 1");
    end
    if ((NO_RW_CHECK != 0) && (NO_RW_CHECK != 1)) begin : g_bad_rw
      $error("cov_engine_ram: NO_RW_CHECK must be 0 or 1");
    end
  endgenerate

  reg [WIDTH-1:0] rd_q;

  generate
    if (NO_RW_CHECK != 0) begin : g_free
      (* no_rw_check *)
      reg [WIDTH-1:0] mem [0:DEPTH-1];
      always @(posedge clk) begin
        if (we_i) mem[waddr_i] <= wdata_i;
        if (re_i) rd_q <= mem[raddr_i];
      end
    end else begin : g_checked
      reg [WIDTH-1:0] mem [0:DEPTH-1];
      always @(posedge clk) begin
        if (we_i) mem[waddr_i] <= wdata_i;
        if (re_i) rd_q <= mem[raddr_i];
      end
    end
  endgenerate

  generate
    if (OUT_REG != 0) begin : g_oreg
      reg [WIDTH-1:0] out_q;
      always @(posedge clk) begin
        if (re_i) out_q <= rd_q;
      end
      assign rdata_o = out_q;
    end else begin : g_noreg
      assign rdata_o = rd_q;
    end
  endgenerate

endmodule
`default_nettype wire
