h_t_m: 0.1
source: 'cargo run --release --example walking_table (scripted climb, configs/gait/climb.yaml, 20 cycles at most); climbs that failed before the top, so E_W is the energy per metre of the walking they did: 0.5, 1, 1.5, 2, 2.5, 3, 3.5, 4'
points:
- rise_ht: 0.5
  rise_m: 0.05
  energy_j_per_m: 1615.0959671783698
- rise_ht: 1.0
  rise_m: 0.1
  energy_j_per_m: 2222.4523454781242
- rise_ht: 1.5
  rise_m: 0.15000000000000002
  energy_j_per_m: 3072.938661899555
- rise_ht: 2.0
  rise_m: 0.2
  energy_j_per_m: 3168.4181321633387
- rise_ht: 2.5
  rise_m: 0.25
  energy_j_per_m: 2893.8404449160626
- rise_ht: 3.0
  rise_m: 0.30000000000000004
  energy_j_per_m: 1045.194826177906
- rise_ht: 3.5
  rise_m: 0.35000000000000003
  energy_j_per_m: 1144.2289878482234
- rise_ht: 4.0
  rise_m: 0.4
  energy_j_per_m: 2133.0418101104565
