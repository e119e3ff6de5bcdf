# Spectral correlation at one cyclic frequency alpha versus frequency f.
std_msgs/Header header
string signal                   # "raw" or "residual" (after DRS)
float64 alpha_hz
float64 f0_hz                   # frequency of the first level_db value
float64 df_hz                   # bin spacing
float32[] level_db              # 10 log10 |S(alpha, f)|
float32[] baseline_db           # the baseline's level (empty without a baseline)
float32[] difference_db         # level_db - baseline_db (empty without a baseline)
