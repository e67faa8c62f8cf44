// The environment's budget of the engine-level formal wrappers (fv_engine_job /
// _long): at most BUDGET cycles, placed freely, in which the environment holds back
// (the host an input beat, the sink an output beat). `hold_free` is the free choice to
// hold back in this cycle, `at` says that holding back counts in it (the host streams /
// a beat is offered); `hold` is the choice the budget allows: once BUDGET such cycles
// are spent it is low (the host sends a beat in every cycle, the sink takes every beat).
// BUDGET -1: no limit; 0: never held back (no counter at all). The counter counts only
// spent cycles, so it never passes BUDGET (no wrap, no saturation needed) and its width
// follows from BUDGET.
module fv_budget #(
  parameter integer BUDGET = -1
) (
  input  wire clk,
  input  wire rst,
  input  wire hold_free,
  input  wire at,
  output wire hold
);
  generate
    if (BUDGET < 0) begin : g_free
      assign hold = hold_free;
    end else if (BUDGET == 0) begin : g_none
      assign hold = 1'b0;
    end else begin : g_count
      localparam integer W = $clog2(BUDGET + 1);
      reg [W-1:0] spent;
      assign hold = hold_free && (spent < BUDGET);
      always @(posedge clk)
        if (rst) spent <= {W{1'b0}};
        else if (hold && at) spent <= spent + 1'b1;
    end
  endgenerate
endmodule
