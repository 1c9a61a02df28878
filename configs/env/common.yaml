# What every cricket_gym environment reads (rust_env/src/env/config.rs, EnvConfig). The task
# files (stairs.yaml, gait_tune.yaml, mode_switch.yaml) are merged over this one, key by key,
# and an environment's keyword arguments over both. Unknown keys are errors.
#
# ASSUMPTION marks a number the paper does not give; where it came from is said beside it.

rise_ht: 1.0          # step rise in track heights h_t; a number or [low, high] drawn at reset (the paper: 1-4)
tread_m: 0.6          # ASSUMPTION: tread depth, as configs/sim.yaml's stairs default (the paper is silent)
n_steps: 1            # steps of the staircase (the paper climbs one)
friction: 0.8         # ASSUMPTION: rubber track on concrete, as rust_env/src/physics/terrain.rs DEFAULT_FRICTION
domain_randomization: false  # true: every reset draws the robot's scales from `randomize` (the keyword argument of the same name); false: the nominal robot
randomize:            # domain-randomisation ranges: relative scales drawn from the reset seed when domain_randomization is true
  mass_scale: [0.9, 1.1]       # ASSUMPTION: +-10 % on every link mass; legged_gym adds up to +-1 kg to its base, +-4.4 % of the Cricket's 22.6 kg (configs/robot/cricket.urdf), so this is wider
  friction_scale: [0.8, 1.2]   # ASSUMPTION: +-20 % on terrain and belt friction, as legged_gym's friction range
  motor_scale: [0.9, 1.1]      # ASSUMPTION: +-10 % on K_t and K_emf of every motor together (motor-to-motor spread; the paper is silent)
max_tilt_rad: 0.8     # ASSUMPTION: 46 deg of body tilt is a fall (legged_gym ends episodes on base contact; we add tilt)
terminate_on_body_contact: true
terminate_on_gait_failure: true   # CricketStairs-v0 (residual) and CricketModeSwitch-v0 (walking): the scripted gait giving up ends the episode as a failure
max_cycles: 40        # gait cycles of the scripted climb (a 1 h_t climb uses about 6)
log_actuators: false  # info["actuator_log"]: tau and theta-dot of every physics step (for checking eq. 8)

# CricketStairs-v0
residual: true
residual_scale_rad: 0.1        # ASSUMPTION: +-0.1 rad on each joint target, as residual-RL papers use 5-20 % of range
track_residual_scale_m_s: 0.05
max_track_speed_m_s: 0.3       # absolute mode: belt speed of action +-1 (the rolling gait runs at 0.2)
phase_period_s: 10.0           # absolute mode: period of the phase observation
reward:
  progress_per_m: 10.0         # per metre of forward body progress
  energy_per_j: 0.002          # ASSUMPTION: 500 J (about a 1 h_t climb) costs as much as 0.1 m of progress
  stability: 0.01              # per step, times clip(margin / stability_clip_m, -1, 1)
  stability_clip_m: 0.05
  fall_penalty: 10.0
  success_bonus: 10.0

# CricketGaitTune-v0
gait_bounds:                   # action -1 / 0 / +1 = low / configs/gait/climb.yaml / high
  stride_m: [0.03, 0.12]
  clearance_m: [0.04, 0.12]
  lift_margin_m: [0.02, 0.10]
  max_joint_acc_rad_s2: [1.0, 4.0]
max_loop_s: 30.0               # a movement loop longer than this is a failure
efficiency:
  energy_per_m_scale: 0.0001   # reward = -scale x J/m (a 2000 J/m loop gives -0.2)
  min_distance_m: 0.02         # divide by at least this distance
  success_bonus: 5.0
  failure_penalty: 5.0
  switch_penalty: 0.0          # CricketModeSwitch-v0: reward -= this on each change of mode. ASSUMPTION, off: the 6000-step PPO of configs/train/ppo.yml trained with 0 / 0.1 / 0.2 / 0.3 makes 72 / 88 / 28 / 1.1 switches per course at 610 / 410 / 550 / 1531 J/m on validation seeds 100-119 (cricket-gym evaluate <run>/final.zip --episodes 20 --seed 100); none both stops chattering and keeps the energy, so the knob is left for longer runs

# CricketModeSwitch-v0
course:                        # rust_env/src/physics/terrain.rs CourseSpec; its defaults are assumptions
  length_m: 12.0
  min_height_ht: 0.0
  max_height_ht: 4.0
decision_period_s: 1.0
roll_speed_m_s: 0.2            # configs/gait/roll.yaml's test speed
energy_window_s: 2.0           # ASSUMPTION: 0.4 m of rolling at 0.2 m/s smooths the 50 Hz energy samples
walking_energy_table: walking_energy.yaml
goal_fraction: 0.9
