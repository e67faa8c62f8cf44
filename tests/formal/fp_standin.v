// Formal stand-ins for rtl/fp_mul.v and rtl/fp_add.v (engine-level properties only).
// Same module names, parameters and ports, and the same latency (fp_latency.vh) for
// out_valid; the result value is free (a fresh unconstrained value every cycle). The
// engine-level properties concern control and the buses, so they must hold for any
// arithmetic result; leaving the 64-bit datapath out keeps the solver's problem small.

// the common body: out_valid is in_valid LATENCY cycles later, y is free
module fp_standin_unit #(
  parameter integer WIDTH   = 64,
  parameter integer LATENCY = 1
) (
  input  wire             clk,
  input  wire             rst,
  input  wire             in_valid,
  input  wire [WIDTH-1:0] a,
  input  wire [WIDTH-1:0] b,
  output wire             out_valid,
  output wire [WIDTH-1:0] y
);
  reg [LATENCY-1:0] v_q;
  always @(posedge clk) v_q <= rst ? {LATENCY{1'b0}} : {v_q, in_valid};
  assign out_valid = v_q[LATENCY-1];
  (* anyseq *) reg [WIDTH-1:0] free_y;
  assign y = free_y;
  wire unused = ^{a, b};
endmodule

module fp_mul #(
  parameter integer EXP_W  = 11,
  parameter integer FRAC_W = 52
) (
  input  wire                  clk,
  input  wire                  rst,
  input  wire                  in_valid,
  input  wire [EXP_W+FRAC_W:0] a,
  input  wire [EXP_W+FRAC_W:0] b,
  output wire                  out_valid,
  output wire [EXP_W+FRAC_W:0] y
);
  `include "fp_latency.vh"
  fp_standin_unit #(.WIDTH(EXP_W + FRAC_W + 1), .LATENCY(FP_MUL_LATENCY)) u_unit (
    .clk (clk), .rst (rst), .in_valid (in_valid), .a (a), .b (b),
    .out_valid (out_valid), .y (y)
  );
endmodule

module fp_add #(
  parameter integer EXP_W  = 11,
  parameter integer FRAC_W = 52
) (
  input  wire                  clk,
  input  wire                  rst,
  input  wire                  in_valid,
  input  wire [EXP_W+FRAC_W:0] a,
  input  wire [EXP_W+FRAC_W:0] b,
  output wire                  out_valid,
  output wire [EXP_W+FRAC_W:0] y
);
  `include "fp_latency.vh"
  fp_standin_unit #(.WIDTH(EXP_W + FRAC_W + 1), .LATENCY(FP_ADD_LATENCY)) u_unit (
    .clk (clk), .rst (rst), .in_valid (in_valid), .a (a), .b (b),
    .out_valid (out_valid), .y (y)
  );
endmodule
