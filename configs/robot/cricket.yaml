# The Cricket leg-tracked quadruped: what the URDF cannot say.
# Read by rust_env/src/robot/config.rs (RobotConfig; unknown keys are errors). Units are SI.
#
# ASSUMPTIONS. The paper (Wang & Ramirez-Serrano, AIM 2016) gives the D-H table, the energy model
# and the gait, but no motor constants, gains or track numbers. Every number below is an
# assumption unless it says otherwise, and says where it came from:
# - Joint motors: HEBI X8-16-class actuators (HEBI's Cricket kit uses five per leg): about 3.3 rad/s
#   no-load speed and under 40 N·m peak on a 24 V supply. With gearing folded into the joint-side
#   constants, K_emf = U / no-load speed = 24 / 3.3 = 7.27 V·s/rad, K_t = K_emf (SI units), and
#   R_a = K_t·U / stall torque = 7.27·24 / 40 = 4.36 ohm. torque_limit_nm: 38 (just under peak).
#   armature 0.05 kg·m²: the rotor inertia reflected through a reduction of the order of 1000:1
#   (X8-class actuators are geared far higher; 0.05 is a conservative floor). Without it the
#   explicit PD loop on 1 kg links is unstable at any affordable physics step.
# - Track motors: an X8-9-class actuator (about 8.4 rad/s no load, about 20 N·m peak) driving a
#   pulley of radius h_t/2: K_emf = 24/8.4 = 2.857, R_a = 2.857·24/20 = 3.43 ohm.
# - h_t = 0.1 m: fits both the D-H link lengths and the companion CLAWAR 2016 study (steps up to
#   4 wheel radii = 0.392 m, radius about 0.098 m).
# - PD gains: chosen so a 1.2 kg distal link settles in about 0.05 s without overshoot and the
#   explicit PD loop stays stable at the default physics step (kd·dt/I < 2).
# - Belt rolling resistance 0.03 of normal load and 2 N·s/m viscous drag: typical of small rubber
#   tracks on hard ground (rolling resistance 0.02-0.05); they make rolling cost energy on flat.
# - Belt drive: 5 kg of motor, gearing and belt reflected to the belt, and a speed loop of
#   500 N per m/s (settles in about 10 ms; stable at the physics step since kp·dt/m < 2).
urdf: cricket.urdf
h_t_m: 0.1
body_link: body
legs: [fl, fr, rl, rr]
track_friction: 0.9     # rubber belt on concrete/wood, assumption
link_friction: 0.5      # aluminium links and body, assumption
motor_models:
  x8_16:
    k_t: 7.27
    k_emf: 7.27
    r_a: 4.36
    supply_v: 24.0
    torque_limit_nm: 38.0
    armature_kg_m2: 0.05
  x8_9_track:
    k_t: 2.857
    k_emf: 2.857
    r_a: 3.43
    supply_v: 24.0
    torque_limit_nm: 20.0
# Rolling posture of the front-left leg: thigh down and slightly back, knee bent forward, track level
# with the ground, its joint-4 end under the shoulder. The other legs take its mirror image through
# posture_sign (see rust_env/src/robot/kinematics.rs). ASSUMPTION (the paper gives no rolling posture):
# chosen by `cargo run --release --example internal_forces -- --posture 0,T2,T3,T4` over a grid of
# level-track postures for the least joint holding heat: with the legs under the body the weight
# passes close to the pitch axes, so the joints hold 0.2-0.8 W instead of 3.3 W, and the compliant
# legs no longer splay (the splay was what the belts fought). Body 0.33 m up, 0.25 m stability margin.
initial_posture_fl: [0.0, 1.9, -0.5, -1.4]
posture_sign:
  fl: [1.0, 1.0, 1.0, 1.0]
  fr: [1.0, -1.0, -1.0, -1.0]
  rl: [1.0, -1.0, -1.0, -1.0]
  rr: [1.0, 1.0, 1.0, 1.0]
# ki / integral_limit_nm: an optional integral term on the joint loop (servo actuators hold position
# under load). Off (0) by default: on all four planted legs it makes the over-constrained stance fight
# itself (with it on, the tracks slide 10-20 cm during a climb).
joints:
  fl_joint1: {motor: x8_16, kp: 150.0, kd: 3.0, ki: 0.0, integral_limit_nm: 30.0}
  fl_joint2: {motor: x8_16, kp: 200.0, kd: 4.0, ki: 0.0, integral_limit_nm: 30.0}
  fl_joint3: {motor: x8_16, kp: 150.0, kd: 3.0, ki: 0.0, integral_limit_nm: 30.0}
  fl_joint4: {motor: x8_16, kp: 100.0, kd: 1.5, ki: 0.0, integral_limit_nm: 30.0}
  fr_joint1: {motor: x8_16, kp: 150.0, kd: 3.0, ki: 0.0, integral_limit_nm: 30.0}
  fr_joint2: {motor: x8_16, kp: 200.0, kd: 4.0, ki: 0.0, integral_limit_nm: 30.0}
  fr_joint3: {motor: x8_16, kp: 150.0, kd: 3.0, ki: 0.0, integral_limit_nm: 30.0}
  fr_joint4: {motor: x8_16, kp: 100.0, kd: 1.5, ki: 0.0, integral_limit_nm: 30.0}
  rl_joint1: {motor: x8_16, kp: 150.0, kd: 3.0, ki: 0.0, integral_limit_nm: 30.0}
  rl_joint2: {motor: x8_16, kp: 200.0, kd: 4.0, ki: 0.0, integral_limit_nm: 30.0}
  rl_joint3: {motor: x8_16, kp: 150.0, kd: 3.0, ki: 0.0, integral_limit_nm: 30.0}
  rl_joint4: {motor: x8_16, kp: 100.0, kd: 1.5, ki: 0.0, integral_limit_nm: 30.0}
  rr_joint1: {motor: x8_16, kp: 150.0, kd: 3.0, ki: 0.0, integral_limit_nm: 30.0}
  rr_joint2: {motor: x8_16, kp: 200.0, kd: 4.0, ki: 0.0, integral_limit_nm: 30.0}
  rr_joint3: {motor: x8_16, kp: 150.0, kd: 3.0, ki: 0.0, integral_limit_nm: 30.0}
  rr_joint4: {motor: x8_16, kp: 100.0, kd: 1.5, ki: 0.0, integral_limit_nm: 30.0}
tracks:
  fl: {link: fl_link4, motor: x8_9_track, pulley_radius_m: 0.05, pulley_axis: [0.0, 0.0, 1.0], rolling_resistance: 0.03, viscous_n_s_per_m: 2.0, speed_kp_n_s_per_m: 500.0, belt_mass_kg: 5.0}
  fr: {link: fr_link4, motor: x8_9_track, pulley_radius_m: 0.05, pulley_axis: [0.0, 0.0, 1.0], rolling_resistance: 0.03, viscous_n_s_per_m: 2.0, speed_kp_n_s_per_m: 500.0, belt_mass_kg: 5.0}
  rl: {link: rl_link4, motor: x8_9_track, pulley_radius_m: 0.05, pulley_axis: [0.0, 0.0, 1.0], rolling_resistance: 0.03, viscous_n_s_per_m: 2.0, speed_kp_n_s_per_m: 500.0, belt_mass_kg: 5.0}
  rr: {link: rr_link4, motor: x8_9_track, pulley_radius_m: 0.05, pulley_axis: [0.0, 0.0, 1.0], rolling_resistance: 0.03, viscous_n_s_per_m: 2.0, speed_kp_n_s_per_m: 500.0, belt_mass_kg: 5.0}
