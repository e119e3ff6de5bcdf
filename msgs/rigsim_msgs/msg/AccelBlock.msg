# One block of one accelerometer channel.
std_msgs/Header header          # stamp = time of the first sample; frame_id = sensor location
uint64 first_sample_index       # stream index of the first sample (gap detection)
float64 sample_rate_hz          # 48000 by default
string unit                     # "m/s^2"
float32[] samples
