# The rolling controller's parameters. Read by rust_env/src/locomotion/rolling.rs (RollParams);
# unknown keys are errors. The rolling posture itself is the robot's initial posture
# (configs/robot/cricket.yaml, initial_posture_fl). Every rise-dependent quantity (flipper
# angle, when a pair has mounted) is computed from the sensed step height, not from this file.
#
# ASSUMPTIONS. The paper gives no numbers for rolling over steps; each value below says where it
# came from. "Tuned" means: chosen by running the simulated robot (rust_env/tests/rolling.rs,
# `cargo run --release --example roll`) at 0.2 m/s onto 1 h_t and into 3 h_t steps.
lookahead_m: 0.6             # height map searched this far ahead of each pair's leading track ends (assumption: a short-range depth sensor; > the trigger distance plus a track length)
scan_step_m: 0.01            # sampling step of that search (assumption: 1 cm, a tenth of h_t)
min_rise_m: 0.02             # rises below this are rolled over in the rolling posture (assumption: 0.2 h_t, well inside the 0.05 m track radius)
trigger_distance_m: 0.20     # a pair turns its tracks into flippers when an edge is this close to its leading track ends (tuned: time to finish the joint move at 0.2-0.3 m/s)
edge_clearance_m: 0.03       # a flipper's leading end is raised so its underside is this far above the step top (tuned; 0.3 h_t)
max_flipper_pitch_rad: 0.8   # largest flipper elevation above the ground; with the 0.2196 m track and edge_clearance_m the flippers mount rises up to 0.2196·sin(0.8) − 0.03 = 0.128 m ≈ 1.3 h_t (assumption: the rolling mode is meant for rises up to about h_t; higher ones are for walking)
mounted_tolerance_m: 0.01    # a pair has mounted when the terrain under its trailing track ends is within this of the sensed top level (assumption: 1 cm)
max_joint_acc_rad_s2: 4.0    # joint acceleration limit of the reconfiguring moves (assumption: quick enough to finish within the trigger distance)
stall_window_s: 1.5          # stall detection window (assumption: several times the 0.2 s belt/joint settling)
brace_posture_fl: [0.0, 1.3, -0.5, -0.8]  # tracks spread fore and aft (tips 0.52 m ahead of and behind the body centre), taken before an obstacle the flippers cannot mount: rolling into a 3 h_t riser in the rolling posture tips the robot over backwards, in this one it stalls (measured: `cargo test --test tracks`)
brace_distance_m: 0.3        # brace when such an obstacle is this far ahead of the front tracks (tuned over 0.3-0.6 m on 1.5-4 h_t risers, `cricket-gym climb`'s rolling sweep: at 0.3 m the tracks meet a 3-4 h_t riser while still spreading and the robot stalls at its foot without touching it with the body; at 0.5-0.6 m the front tracks climb it and the body rests on its edge)
stall_min_progress_m: 0.01   # stalled: over the window the body neither advanced nor rose by this much (assumption: 1 cm, far below 1.5 s of motion at any useful speed)
# The posture without internal forces (rust_env/src/locomotion/posture.rs): joint targets offset
# so the joints carry the least-heat distribution of the weight, corrected from the measured
# contact forces, and belts that share the traction by normal load. ASSUMPTIONS, tuned on flat
# ground and 1 h_t steps at 0.2 m/s (`cargo run --release --example internal_forces`).
posture:
  enabled: true
  force_gain: 0.3               # fraction of the joint-torque error removed per control step (tuned: converges in about 10 steps without ringing)
  max_offset_rad: 0.2           # largest joint-target offset (assumption: 0.2 rad x kp 150-200 N·m/rad covers the 38 N·m torque limit)
  planning_friction: 0.02       # tangential/normal force the wanted distribution may use (assumption: near zero, no internal force)
  fallback_friction: 0.5        # friction of the least-tangential fallback on a slope or an edge (assumption: below the 0.9 rubber-on-concrete of cricket.yaml)
  min_normal_n: 2.0             # a track with less normal force carries nothing (assumption: 1 % of the weight)
  replan_distance_m: 0.01       # solve the distribution again when a contact moves 1 cm in the body frame or the body turns 0.01 rad (assumption)
  belt_share_gain_m_s_per_n: 0.002  # belt speed trim per newton of load error (tuned)
  max_belt_trim_m_s: 0.05       # largest belt speed trim (assumption: a quarter of the 0.2 m/s rolling speed)
