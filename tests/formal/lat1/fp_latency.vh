// Formal-only FP latencies (tests/formal/engine_job.sby): the engine is written for any
// FP_MUL_LATENCY >= 1 and FP_ADD_LATENCY in 1 .. 16 (rtl/README.md, cycle model); the
// whole-job BMC uses 1 / 1 so that a job fits a depth the solver can reach. The
// synthesised units' latencies are those of rtl/fp_latency.vh.
localparam integer FP_MUL_LATENCY = 1;
localparam integer FP_ADD_LATENCY = 1;
