h_t_m: 0.1
source: 'cargo run --release --example walking_table (scripted climb, configs/gait/climb.yaml, 20 cycles at most); climbs that failed before the top, so E_W is the energy per metre of the walking they did: 3.5, 4'
points:
- rise_ht: 0.5
  rise_m: 0.05
  energy_j_per_m: 477.94996727375053
- rise_ht: 1.0
  rise_m: 0.1
  energy_j_per_m: 542.7387995784177
- rise_ht: 1.5
  rise_m: 0.15000000000000002
  energy_j_per_m: 672.6129480797952
- rise_ht: 2.0
  rise_m: 0.2
  energy_j_per_m: 813.6827860945498
- rise_ht: 2.5
  rise_m: 0.25
  energy_j_per_m: 961.7819915637643
- rise_ht: 3.0
  rise_m: 0.30000000000000004
  energy_j_per_m: 1252.3193821464602
- rise_ht: 3.5
  rise_m: 0.35000000000000003
  energy_j_per_m: 1278.236941048622
- rise_ht: 4.0
  rise_m: 0.4
  energy_j_per_m: 1403.3833489217664
