# The scripted gait's parameters (Section III of the paper). Read by
# rust_env/src/locomotion/params.rs (GaitParams); unknown keys are errors. ASSUMPTIONS: the
# paper gives none of these numbers; the values below are what walks the simulated robot on
# flat ground with a positive stability margin at every step (rust_env/tests/stance.rs).
# "Tuned" values were chosen by climbing the simulated robot on copies of configs/
# (`cargo run --release --example climb -- <rises>` with CRICKET_GYM_CONFIG_DIR, and
# CRICKET_CLIMB_SCALES for a randomised robot; tools/tune_climb.py drives it); the searches
# and their figures are in docs/results/README.md.
stride_m: 0.06               # how far a leg moves forward in one movement loop
clearance_m: 0.05            # how high a leg lifts (the joints' compliance eats 2-4 cm of it). Tuned with the body settings below (tools/tune_climb.py)
body_shift_m: 0.07           # forward/backward body shift before the front/rear legs move
max_joint_acc_rad_s2: 3.5    # joint acceleration limit of every quintic move (held constant, as the paper). Tuned: the most robust of a sweep over 3.0-6.0 rad/s² and slide speeds of 0.1-0.2 m/s (nominal climbs at 0.5, 0.6, ..., 2.1 h_t; 30 randomised robots at 1, 1.5 and 2 h_t; the 45 corners of the domain randomisation); higher limits climb faster, toward the paper's 36-41 s, but lose rises, margin or randomised robots
min_stability_margin_m: 0.02 # a leg lifts only if the other three legs' margin is at least this
settle_s: 0.1                # hold after each move
walking_posture_fl: [0.0, 2.0, -1.6, -0.4]  # crouched posture with room to reach (rad)
# Climbing (the phases of Fig. 4). ASSUMPTIONS as above: the paper gives no numbers.
body_height_m: 0.27          # body-centre height above the mean support level: room for a front leg to fold over a riser (tuned, see clearance_m; in the search 0.28 climbed as well but lost more of the domain-randomisation corners)
body_clearance_m: 0.04       # gap kept between the body's underside and the terrain below it
edge_margin_m: 0.0           # a planted track keeps this far (beyond its capsule radius) from the far edge of its level
max_step_m: 0.45             # longest forward move of a leg in one loop (onto a step)
press_m: 0.005               # a touching-down track is aimed this far into the surface
max_body_shift_m: 0.25       # largest body shift from the feet's centre tried before a lift
lift_margin_m: 0.06          # before a lift the body shifts to the minimum margin plus this (predicted)
leveller_gain: 0.7           # fraction of the body's height/tilt error corrected after each move
belt_hold_gain: 5.0           # planted belts are held in place: speed command -= gain x creep (1/s)
max_span_m: 1.3              # a front leg steps only as far as keeps the stance (front tip to rear tip) this short (tuned, see clearance_m)
climb_posture_fl: [0.0, 2.0, -1.6, -0.4]  # the walking posture: tracks level, standing on their whole length
track_pitch_rad: 0.0         # preferred tip-down pitch of a planted track while climbing
min_foot_gap_m: 0.66         # a rear tip stays this far behind the front tip on its side
foot_y_m: 0.249               # tips land this far from the centre line (outboard of the 0.249 m leg plane, clear of the joint-1 singularity)
level_step_m: 0.10           # along one level a rear tip steps at most this far ahead of the other rear tip (they leapfrog)
edge_clearance_m: 0.03       # a leg stepping onto a level first lifts its tip this far above that level (then swings at clearance_m above the terrain)
max_side_shift_m: 0.08       # largest sideways body shift, tried only when forward/backward shifts cannot give a lift its margin (tuned, see clearance_m)
min_supported_track_m: 0.15  # a planted track rests level on at least this much of its length (its forward part); the rest may overhang the edge it stepped past
front_lift_margin_m: 0.03    # lift_margin_m for the front legs (a front leg stepping up needs the body as far forward as the margin allows); a front lift no body position gives it is planned with min_stability_margin_m alone (the short stance on a 0.6 m tread after a step-up needs it)
rear_first: true             # Phase 1: walk the rear legs up close before the front legs step up (tuned, see clearance_m: with the rear legs back, a front lift over a riser above 1.3 h_t tilts the body onto the lifting leg)
rear_slide: true             # ... and the rear tracks close up by sliding on the ground (belt driven, the legs following, the front tracks planted) instead of stepping 4 times (false: four rear lifts; the slide measured faster and surer on randomised robots at 2 h_t)
roll_phase2: true            # Phase 2 rolls on all four belts and slides planted tracks instead of walking (the paper walks; see rust_env/src/locomotion/climb.rs for why)
slide_speed_m_s: 0.1          # peak belt speed of a sliding move, the legs following the belts (ASSUMPTION: half the rolling speed of roll.yaml); a roll has roll_speed_m_s
riser_gap_m: 0.03            # a rear track's front end stops this far from the riser before it steps up
# Faster-gait options, all on; each can be turned off here (docs/results/README.md, "A faster gait").
# Together they climb 1 h_t in 40.9 s, 2 h_t in 43.3 s and 3 h_t in 51.6 s (`cricket-gym climb`; all
# off: 52.8, 57.5, 64.4 s; the paper: 36, 41, 41.45 s), with all 28 nominal rises 0.5-3.2 h_t climbed, 1.2 h_t dipping
# below zero margin (off: 27, 3.1 h_t dipping, 2.9 h_t failing), 58 of the 84 staircases to the top
# (off: 62) and about as many randomised robots.
swing_through: true          # a swing passes its lift waypoints in one move and its forward waypoints in another (trajectory::JointPath: quintic segments with continuous speed and acceleration) instead of stopping at each (by itself: 1 h_t in 45.7 s, against 52.8 s with every faster-gait option off)
retry_short_lifts: true      # a rear step-up whose measured margin falls short after the body shift is planned again (Phase 3 tries a few plans) instead of ending the climb (without it the 2.9 h_t climb ends on a lift that meets 0.0194 m against 0.02 m)
rear_lift_relief: true       # a rear lift outside Phase 3 with no plan for its full lift_margin_m is planned with less, as a front lift is (front_lift_margin_m; without it the gait stalls on the 3-step 0.6 m-tread staircase)
roll_speed_m_s: 0.2          # peak belt speed of a roll (all four tracks together, the joints still): roll.yaml's rolling speed (ASSUMPTION; unset, a roll runs at slide_speed_m_s; at 0.15, 3 h_t does not climb)
# Phase 3 of the rolling gait: the rear legs' step-up (ASSUMPTIONS). The body stands body_ahead_m past the
# riser with the front tips front_reach_m ahead of it, at step_up.body_height_m over its supports, and the
# first rear track lands foot_y_m from the centre line. Tuned: a random search of these six values (120
# samples, nominal robot, 1-2.5 h_t), then a coordinate search from its best scored on nominal climbs at
# 1-2 h_t and randomised robots at 1 and 2 h_t (tools/tune_climb.py --hill '{...}' --rises 1 1.3 1.5 1.8 2
# --dr 8); a coordinate search over five Phase 1 values from there kept them all (body_height_m 0.28
# scored higher on 16 randomised robots but climbed fewer of the 45 corners).
step_up: {lift_margin_m: 0.01, max_side_shift_m: 0.15, min_supported_track_m: 0.15, foot_y_m: 0.25, body_height_m: 0.28, body_ahead_m: 0.14, front_reach_m: 0.28}
# The search-based planner (rust_env/src/locomotion/planner/, PlannerParams): off, so climbs use the
# rule-based gait above. ASSUMPTIONS, set by hand while building the planner (cargo run --release
# --example plan_step -- <rises>): the lattice and the body poses it searches, its clearances and
# margins (the rule-based gait's, a little looser), and weighted A*'s weight; not yet tuned by any grid.
planner:
  enabled: false            # true: run_climb and `cargo run --example climb` (CRICKET_CLIMB_PLANNER=search) plan by search
  lattice_m: 0.04           # spacing of the candidate track placements along x
  max_step_m: 0.45          # longest swing (the rule-based gait's max_step_m)
  max_back_step_m: 0.2      # longest backward swing (staggering the front tracks before a rear lift)
  tilts_rad: [0.0, 0.3, 0.4, 0.5, 0.6, 0.9, 1.2, -0.3]  # tip-down tilts of a planted track (negative: resting on its wrist end); 0.4 is the rear tracks' tilt in the rule-based gait's stance before its rear lifts at 2 h_t (`PLAN_FROM_LOOP=3 cargo run --release --example plan_step -- 2`)
  knee_flip_legs: []        # legs whose swings may cross to the other knee branch in the air, through the stretched leg (none: no plan found so far uses a flip, and the extra candidates slow the search; [2, 3] plans from the rule-based gait's pre-lift stance at 1 h_t, where the posture's branch has none: see docs/results/README.md)
  clearance_m: 0.05         # swing clearance over the terrain under the path (clearance_m above)
  min_margin_m: 0.02        # every stance and lift (min_stability_margin_m above)
  lift_margin_m: 0.03       # extra margin planned for a lift (the joints' compliance eats some)
  body_clearance_m: 0.03
  link_clearance_m: 0.01
  min_support_m: 0.12       # a level track rests on at least this much of its length
  body_height_m: 0.17       # body centre above the tracks' mean axis line (the climbing posture: 0.163)
  max_body_shift_m: 0.3
  shifts_m: [0.1, 0.2, -0.1] # body shifts over four planted tracks tried as motions of their own (+ forward). Measured (`CRICKET_CLIMB_PLANNER=search cargo run --release --example climb -- 0.5 1`): with them 0.5 h_t climbs on 785 J in 45.3 s, without on 1,023 J in 57.4 s; 1 h_t on 1,036 J against 1,083 J, but planning 37 s against 5 s (with rear swings at 40 J in heuristic_step_j)
  side_shifts_m: [0.0]      # sideways body shifts before a lift: none. Over planted tracks a sideways shift turns each leg's plane (joint 1) and the track in it, which then skids on its belt's length: measured (`CRICKET_CLIMB_PLANNER=search cargo run --release --example climb -- 0.5`), a 4 cm shift slid the tracks 4 cm instead of the body, and the climb failed on the drift; without shifts it climbs
  heuristic_step_j: [10.0, 10.0, 20.0, 20.0]  # ASSUMPTION (search guidance): the heuristic's energy of the swing still needed by each track (fl, fr, rl, rr) off the goal level. Measured at 1 h_t (`PLAN_EXP=10000 cargo run --release --example plan_step -- 1`): 10 J each, a plan predicting 536 J in 4,523 expansions; 20 J each, 587 J in 2,778; rear 20 J, 566 J in 1,487; rear 40 J, 662 J in 2,325
  heuristic_weight: 5.0     # weighted A* (1 = A*)
  max_expansions: 10000
