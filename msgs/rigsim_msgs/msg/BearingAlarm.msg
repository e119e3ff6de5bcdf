# Detector output for one bearing.
uint8 OK=0
uint8 WARN=1
uint8 ERROR=2
std_msgs/Header header
uint8 level                     # OK, WARN or ERROR
uint8 bearing                   # the monitored bearing (numbered as in the config's fault section)
string fault_class              # none | localized | extended
string verdict                  # good | inner-localized | outer-localized | inner-extended
float64 indicator_db            # the deciding indicator, dB over its reference
float64 threshold_db            # the threshold it is compared with, dB
uint64 window_first_sample_index
uint64 window_samples
string message
