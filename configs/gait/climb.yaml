# The scripted gait's parameters (Section III of the paper). Read by rust_env/src/gait.rs;
# unknown keys are errors. ASSUMPTIONS: the paper gives none of these numbers; the values
# below are what walks the simulated robot on flat ground with a positive stability margin
# at every step (rust_env/tests/stance.rs, rust_env/src/gait.rs tests).
stride_m: 0.06               # how far a leg moves forward in one movement loop
clearance_m: 0.10            # how high a leg lifts (the joints' compliance eats 2-4 cm of it)
body_shift_m: 0.07           # forward/backward body shift before the front/rear legs move
max_joint_acc_rad_s2: 2.0    # joint acceleration limit of every quintic move (held constant, as the paper)
min_stability_margin_m: 0.02 # a leg lifts only if the other three legs' margin is at least this
settle_s: 0.1                # hold after each move
walking_posture_fl: [0.0, 2.0, -1.6, -0.4]  # crouched posture with room to reach (rad)
