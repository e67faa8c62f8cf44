`default_nettype none
// fp_add_io: fp_add with a register on every input and output, the top used
// for timing (place and route) and simulation-speed measurements: the unit's
// first and last stages are then register-to-register paths.
// Latency: FP_ADD_LATENCY + 2.
module fp_add_io #(
  parameter integer EXP_W  = 11,
  parameter integer FRAC_W = 52
) (
  input  wire                  clk,
  input  wire                  rst,
  input  wire                  in_valid,
  input  wire [EXP_W+FRAC_W:0] a,
  input  wire [EXP_W+FRAC_W:0] b,
  output reg                   out_valid,
  output reg  [EXP_W+FRAC_W:0] y
);

  reg                  v_q;
  reg [EXP_W+FRAC_W:0] a_q, b_q;
  wire                  uv;
  wire [EXP_W+FRAC_W:0] uy;

  always @(posedge clk) begin
    if (rst) begin
      v_q       <= 1'b0;
      out_valid <= 1'b0;
    end else begin
      v_q       <= in_valid;
      out_valid <= uv;
    end
  end

  // Plain registers, no enables: the unit behind them ignores its inputs
  // without in_valid and holds y while idle. (Valid-gated, they were two
  // data-dependent branches per cycle in the simulation model, the same for
  // every fp_add revision the simulation-speed benchmark compares.)
  always @(posedge clk) begin
    a_q <= a;
    b_q <= b;
    y   <= uy;
  end

  fp_add #(
    .EXP_W (EXP_W),
    .FRAC_W(FRAC_W)
  ) u_add (
    .clk      (clk),
    .rst      (rst),
    .in_valid (v_q),
    .a        (a_q),
    .b        (b_q),
    .out_valid(uv),
    .y        (uy)
  );

endmodule
`default_nettype wire
