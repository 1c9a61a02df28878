h_t_m: 0.1
source: 'cargo run --release --example walking_table (scripted climb, configs/gait/climb.yaml, 20 cycles at most); climbs that failed before the top, so E_W is the energy per metre of the walking they did: 1.5, 2, 2.5, 3, 3.5, 4'
points:
- rise_ht: 0.5
  rise_m: 0.05
  energy_j_per_m: 781.7593608682322
- rise_ht: 1.0
  rise_m: 0.1
  energy_j_per_m: 1027.8787187848632
- rise_ht: 1.5
  rise_m: 0.15000000000000002
  energy_j_per_m: 1277.2570144371489
- rise_ht: 2.0
  rise_m: 0.2
  energy_j_per_m: 1736.659946000521
- rise_ht: 2.5
  rise_m: 0.25
  energy_j_per_m: 1542.1308042271326
- rise_ht: 3.0
  rise_m: 0.30000000000000004
  energy_j_per_m: 1022.6887512073797
- rise_ht: 3.5
  rise_m: 0.35000000000000003
  energy_j_per_m: 1218.3637589129362
- rise_ht: 4.0
  rise_m: 0.4
  energy_j_per_m: 1119.1898067565546
