localparam integer FP_MUL_LATENCY = 10;
localparam integer FP_ADD_LATENCY = 7;
