h_t_m: 0.1
source: 'cargo run --release --example walking_table (scripted climb, configs/gait/climb.yaml, 20 cycles at most); climbs that failed before the top, so E_W is the energy per metre of the walking they did: 3.5, 4'
points:
- rise_ht: 0.5
  rise_m: 0.05
  energy_j_per_m: 576.7588364709137
- rise_ht: 1.0
  rise_m: 0.1
  energy_j_per_m: 653.8259852670504
- rise_ht: 1.5
  rise_m: 0.15000000000000002
  energy_j_per_m: 947.3993552811488
- rise_ht: 2.0
  rise_m: 0.2
  energy_j_per_m: 1053.399048152596
- rise_ht: 2.5
  rise_m: 0.25
  energy_j_per_m: 1136.5579194921136
- rise_ht: 3.0
  rise_m: 0.30000000000000004
  energy_j_per_m: 1477.2053758673376
- rise_ht: 3.5
  rise_m: 0.35000000000000003
  energy_j_per_m: 1593.9398166443302
- rise_ht: 4.0
  rise_m: 0.4
  energy_j_per_m: 1508.7099249620292
