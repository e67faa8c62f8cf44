localparam integer FP_MUL_LATENCY = 9;
localparam integer FP_ADD_LATENCY = 6;
