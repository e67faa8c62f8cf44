// tb_fp_stream: testbench-only (not synthesizable) streaming wrapper around
// fp_mul / fp_add for long soak runs.
//
// Python writes "aaaa bbbb" hex operand pairs, one per line, to +IN=<file>;
// this bench feeds them to the unit back to back, one per clock (optionally
// with pseudo-random in_valid bubbles, +GAPS=1), writes every y seen with
// out_valid to +OUT=<file>, one hex word per line, and raises done when the
// pipeline has drained. Python only supplies the clock and waits for done, so
// the simulation runs at Verilator speed instead of one Python round trip per
// cycle. Every cycle out_valid is checked against in_valid delayed by the
// latency from fp_latency.vh; the error count is in lat_errors.
module tb_fp_stream #(
  parameter integer EXP_W  = 11,
  parameter integer FRAC_W = 52,
  parameter integer OP_ADD = 0   // 0: fp_mul, 1: fp_add
) (
  input  wire        clk,
  output reg         done,
  output reg  [31:0] n_in,
  output reg  [31:0] n_out,
  output reg  [31:0] lat_errors
);

  `include "fp_latency.vh"

  localparam integer W   = EXP_W + FRAC_W + 1;
  localparam integer LAT = (OP_ADD != 0) ? FP_ADD_LATENCY : FP_MUL_LATENCY;

  reg          rst;
  reg          in_valid;
  reg  [W-1:0] a, b;
  wire         out_valid;
  wire [W-1:0] y;

  generate
    if (OP_ADD != 0) begin : g_add
      fp_add #(.EXP_W(EXP_W), .FRAC_W(FRAC_W)) u_dut (
        .clk(clk), .rst(rst), .in_valid(in_valid), .a(a), .b(b),
        .out_valid(out_valid), .y(y));
    end else begin : g_mul
      fp_mul #(.EXP_W(EXP_W), .FRAC_W(FRAC_W)) u_dut (
        .clk(clk), .rst(rst), .in_valid(in_valid), .a(a), .b(b),
        .out_valid(out_valid), .y(y));
    end
  endgenerate

  integer fd_in, fd_out, r, rst_cnt, drain;
  reg [8*1024-1:0] in_path, out_path;
  reg              gaps, eof;
  reg [15:0]       lfsr;
  reg [LAT-1:0]    vpipe;   // in_valid history, bit LAT-1 = expected out_valid
  reg [W-1:0]      a_rd, b_rd;

  initial begin
    if (!$value$plusargs("IN=%s", in_path)) $fatal(1, "tb_fp_stream: +IN=<file> missing");
    if (!$value$plusargs("OUT=%s", out_path)) $fatal(1, "tb_fp_stream: +OUT=<file> missing");
    gaps = $test$plusargs("GAPS");
    fd_in = $fopen(in_path, "r");
    if (fd_in == 0) $fatal(1, "tb_fp_stream: cannot open %0s", in_path);
    fd_out = $fopen(out_path, "w");
    if (fd_out == 0) $fatal(1, "tb_fp_stream: cannot open %0s", out_path);
    done = 1'b0;
    n_in = 0;
    n_out = 0;
    lat_errors = 0;
    rst = 1'b1;
    rst_cnt = 0;
    drain = 0;
    eof = 1'b0;
    in_valid = 1'b0;
    a = {W{1'b0}};
    b = {W{1'b0}};
    vpipe = {LAT{1'b0}};
    lfsr = 16'hACE1;
  end

  always @(posedge clk) begin
    if (rst) begin
      rst_cnt <= rst_cnt + 1;
      if (rst_cnt == 3) rst <= 1'b0;
    end else if (!done) begin
      // Expected out_valid is in_valid delayed by exactly LAT clocks.
      if (out_valid !== vpipe[LAT-1]) lat_errors <= lat_errors + 1;
      if (out_valid) begin
        $fwrite(fd_out, "%h\n", y);
        n_out <= n_out + 1;
      end
      vpipe <= {vpipe[LAT-2:0], in_valid};

      lfsr <= {lfsr[14:0], lfsr[15] ^ lfsr[13] ^ lfsr[12] ^ lfsr[10]};
      if (!eof && !(gaps && lfsr[2:0] == 3'b000)) begin
        r = $fscanf(fd_in, "%h %h\n", a_rd, b_rd);
        if (r == 2) begin
          a <= a_rd;
          b <= b_rd;
          in_valid <= 1'b1;
          n_in <= n_in + 1;
        end else begin
          eof <= 1'b1;
          in_valid <= 1'b0;
        end
      end else begin
        in_valid <= 1'b0;
        a <= {W{1'b1}};   // junk on idle cycles must not leak out
        b <= {W{1'b1}};
      end

      if (eof) begin
        drain <= drain + 1;
        if (drain == LAT + 2) begin
          $fclose(fd_in);
          $fclose(fd_out);
          done <= 1'b1;
        end
      end
    end
  end

endmodule
