h_t_m: 0.1
source: 'cargo run --release --example walking_table (scripted climb, configs/gait/climb.yaml, 20 cycles at most); climbs that failed before the top, so E_W is the energy per metre of the walking they did: 2.5, 3, 3.5, 4'
points:
- rise_ht: 0.5
  rise_m: 0.05
  energy_j_per_m: 789.0802490700817
- rise_ht: 1.0
  rise_m: 0.1
  energy_j_per_m: 822.3202557744397
- rise_ht: 1.5
  rise_m: 0.15000000000000002
  energy_j_per_m: 1028.8747146988605
- rise_ht: 2.0
  rise_m: 0.2
  energy_j_per_m: 1276.721300069118
- rise_ht: 2.5
  rise_m: 0.25
  energy_j_per_m: 1420.6749469439685
- rise_ht: 3.0
  rise_m: 0.30000000000000004
  energy_j_per_m: 2247.8947364684464
- rise_ht: 3.5
  rise_m: 0.35000000000000003
  energy_j_per_m: 1081.971744546401
- rise_ht: 4.0
  rise_m: 0.4
  energy_j_per_m: 2430.979771327846
