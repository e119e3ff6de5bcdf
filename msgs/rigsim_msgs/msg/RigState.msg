# Ground truth of the simulated rig (labels). Published latched (transient local): once at the
# start and again whenever the timeline or a live parameter changes the running rig.
std_msgs/Header header
float64 shaft_speed_hz          # speed set point at valid_from_sample_index
float64 load_torque_nm          # load set point at valid_from_sample_index
string fault_kind               # none, inner-localized, outer-localized, inner-extended, tooth-crack or tooth-spall
uint8 fault_bearing             # 0..3, numbered as in the config's fault section (a tooth fault's gear is in config_toml)
float64 fault_onset_s           # simulated time of onset (the rig is good before)
float64 fault_size_m            # spall width, extended fault's arc length, crack depth or tooth spall's width, at onset
float64 fault_depth_m           # spall depth limit, or the extended fault's cavity depth (0 for a tooth fault)
float64 fault_roughness_rms_m   # extended fault only
float64 fault_growth_per_s      # relative growth of the size per second after onset
uint64 seed
string config_toml              # the configuration in force from valid_from_sample_index (a change's leaves out the [[event]] timeline: the start's carries it)
uint64 valid_from_sample_index  # the first sample this state holds for: 0 at the start
string cause                    # start, event N (the config's timeline) or parameter
float64[] speed_profile_t_s     # the speed set point from the start or the change that set it on, piecewise linear in time and held outside
float64[] speed_profile_hz      # the points: empty for the constant shaft_speed_hz
float64[] load_profile_t_s      # the load set point likewise
float64[] load_profile_nm       # empty for the constant load_torque_nm
float64 speed_ripple_percent    # sinusoidal ripple on the speed, percent of the speed
float64 speed_ripple_hz         # its frequency
string machine_toml             # the machine as the diagnosis sees it: shafts, bearings, gears, sensors (rigsim's machine description)
