# Ground truth of the simulated rig (labels). Published latched (transient local).
std_msgs/Header header
float64 shaft_speed_hz
float64 load_torque_nm
string fault_kind               # none | inner-localized | outer-localized | inner-extended
uint8 fault_bearing             # 0..3, numbered as in the config's fault section
float64 fault_onset_s           # simulated time of onset (the bearing is good before)
float64 fault_size_m            # spall width, or the extended fault's arc length at onset
float64 fault_depth_m           # spall depth limit, or the extended fault's cavity depth
float64 fault_roughness_rms_m   # extended fault only
float64 fault_growth_per_s      # relative growth of the size per second after onset
uint64 seed
string config_toml              # the complete configuration of the run
