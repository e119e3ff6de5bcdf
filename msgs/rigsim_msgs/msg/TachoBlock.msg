# The tacho pulses inside the same time window as the matching AccelBlock.
std_msgs/Header header
uint64 first_sample_index
float64 sample_rate_hz
uint32 pulses_per_rev
float64[] pulse_sample_positions   # pulse times as fractional sample indices of the stream
