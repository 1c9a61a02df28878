h_t_m: 0.1
source: 'cargo run --release --example walking_table (scripted climb, configs/gait/climb.yaml, 20 cycles at most); climbs that failed before the top, so E_W is the energy per metre of the walking they did: 1.5, 2, 2.5, 3, 3.5, 4'
points:
- rise_ht: 0.5
  rise_m: 0.05
  energy_j_per_m: 977.4776357900199
- rise_ht: 1.0
  rise_m: 0.1
  energy_j_per_m: 1198.8677159069618
- rise_ht: 1.5
  rise_m: 0.15000000000000002
  energy_j_per_m: 3286.788395992075
- rise_ht: 2.0
  rise_m: 0.2
  energy_j_per_m: 3837.2955472875406
- rise_ht: 2.5
  rise_m: 0.25
  energy_j_per_m: 3293.548708647942
- rise_ht: 3.0
  rise_m: 0.30000000000000004
  energy_j_per_m: 1207.6710145363502
- rise_ht: 3.5
  rise_m: 0.35000000000000003
  energy_j_per_m: 1170.4701508940957
- rise_ht: 4.0
  rise_m: 0.4
  energy_j_per_m: 2134.641496741195
