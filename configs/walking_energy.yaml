h_t_m: 0.1
source: 'cargo run --release --example walking_table (scripted climb, configs/gait/climb.yaml, 20 cycles at most); climbs that failed before the top, so E_W is the energy per metre of the walking they did: 2, 2.5, 3, 3.5, 4'
points:
- rise_ht: 0.5
  rise_m: 0.05
  energy_j_per_m: 851.9351247157227
- rise_ht: 1.0
  rise_m: 0.1
  energy_j_per_m: 894.9197891165788
- rise_ht: 1.5
  rise_m: 0.15000000000000002
  energy_j_per_m: 1316.0409483153626
- rise_ht: 2.0
  rise_m: 0.2
  energy_j_per_m: 688.7047144788161
- rise_ht: 2.5
  rise_m: 0.25
  energy_j_per_m: 812.4535746436599
- rise_ht: 3.0
  rise_m: 0.30000000000000004
  energy_j_per_m: 721.8947228369487
- rise_ht: 3.5
  rise_m: 0.35000000000000003
  energy_j_per_m: 707.410950388269
- rise_ht: 4.0
  rise_m: 0.4
  energy_j_per_m: 990.6455870118035
