# Timing of one ComputeCovariance request, as published on /cov_accel/timing
# and logged to the node's MCAP timing log. Times are modelled for the node's hardware
# profile (fpga_sim/profiles.json); none of them is a measurement on a device.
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
float64 fpga_time_s       # total_cycles / clock_hz: the engine alone, host link excluded
float64 backend_wall_s
float64 service_wall_s
float64 max_abs_error     # vs the float64 J P J' reference when validation is on, else NaN
bool success
string clock_source       # where clock_hz comes from: profile, tool, device, figure, RTL hash
float64 link_time_s       # input + output words over the profile's host link model
float64 device_time_s     # fpga_time_s + link_time_s (serial: transfers not overlapped)
uint16 dv_cols            # DV_COLS mask the engine ran with: bit j set = dydxv column j computed
                          # (0x1FFF: all 13; Civera's zero v, w columns skipped: 0x007F);
                          # golden / conventional: 0x1FFF; 0: the request never reached
                          # the backend (refused or the backend failed), or not recorded
uint8 dv_cols_skipped     # dydxv columns left out: 13 - popcount(dv_cols) (software backends: 0)
