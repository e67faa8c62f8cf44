// cov_engine_ram: simple dual-port RAM, one write port, one registered read
// port (read data one cycle after the address; a read of the address being
// written in the same cycle returns the old word). Maps to block RAM.
module cov_engine_ram #(
  parameter integer WIDTH = 64,
  parameter integer DEPTH = 1024,
  parameter integer AW    = (DEPTH > 1) ? $clog2(DEPTH) : 1
) (
  input  wire             clk,
  input  wire             we_i,
  input  wire [AW-1:0]    waddr_i,
  input  wire [WIDTH-1:0] wdata_i,
  input  wire [AW-1:0]    raddr_i,
  output reg  [WIDTH-1:0] rdata_o
);

  reg [WIDTH-1:0] mem [0:DEPTH-1];

  always @(posedge clk) begin
    if (we_i) mem[waddr_i] <= wdata_i;
    rdata_o <= mem[raddr_i];
  end

endmodule
