# Timing of one ComputeCovariance request, as published on /cov_accel/timing
# and logged to the node's MCAP timing log.
std_msgs/Header header
uint64 request_id
string backend            # rtl | golden | conventional
uint32 num_features
uint32 state_dim_in
uint32 lanes
uint64 compute_cycles
uint64 total_cycles       # compute plus streaming in and out at the stated bus widths
uint64 multiplications
float64 clock_hz
float64 fpga_time_s       # total_cycles / clock_hz
float64 backend_wall_s
float64 service_wall_s
float64 max_abs_error     # vs the float64 J P J' reference when validation is on, else NaN
bool success
