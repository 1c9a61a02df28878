# How the simulation runs. Read by rust_env/src/physics/config.rs (SimConfig); every key is optional and
# unknown keys are errors. The physics step and joint model were chosen by measurement: see
# docs/design.md and docs/performance.md.
dt_s: 0.005            # physics step (s): 200 Hz, as legged_gym
substeps: 4            # physics steps per control step: 50 Hz control
joint_model: impulse  # impulse (fast, a few mm of joint play) | multibody (exact, ~5x slower)
solver_iterations: 1   # rapier substeps per physics step
pgs_iterations: 6      # rapier PGS iterations per substep: cheaper than substeps for the same joint play (0-100)
stabilization_iterations: 0  # rapier's unbiased relax pass: off is 8 % cheaper and tighter here (0-100)
ccd: false             # continuous collision detection (nothing tunnels at these speeds)
gravity_m_s2: 9.81      # 0-100 (about 10 g)
terrain: {kind: flat}   # or {kind: stairs, rise_ht: 2, n_steps: 3, ...} or {kind: course, seed: 0, spec: {...}}
start_xy_m: [0.0, 0.0]  # |x|, |y| <= 1e4 m: the physics runs in f32
scan_forward_m: [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1]
scan_lateral_m: [0.0]
max_linear_speed_m_s: 20.0     # of any link, and of any track belt
max_angular_speed_rad_s: 100.0
max_penetration_m: 0.05
max_joint_separation_m: 0.05   # impulse joints open to ~20 mm in lively motion (docs/performance.md); a blow-up goes far beyond
mass_scale: 1.0        # 0.1-10, like friction_scale
friction_scale: 1.0
init_joint_noise_rad: 0.0
