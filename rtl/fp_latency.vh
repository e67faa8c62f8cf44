localparam integer FP_MUL_LATENCY = 4;
localparam integer FP_ADD_LATENCY = 4;
