# The paper's heat seeking as the authors flew it: their temperature flight script, detail for detail.
#
#   bt-seek run trees/paper-heat.yaml                                    # in the simulation
#   bt-seek run trees/paper-heat.yaml --world replay --log ../shared/seed-data/temp/controller/trial4 \
#       --params trees/paper-flights/heat-trial4.yaml                    # decision by decision against a flight
#
# Their script is a blocking loop: while the latest raw reading is under the maximum, avoid if any
# beam reads at or under the threshold, else run (1 s forward, then stop and wait 3 s) if the raw
# reading is above the mean of the last 30 readings (the latest included), else tumble. Nothing is
# checked while a manoeuvre lasts: the decision Selector has memory. Every difference from
# bt-seek's own trees/heat.yaml is in docs/algorithm.md. The script's 30 degC maximum is kept:
# no logged flight reached it (the operators ended them by hand), and the simulated fire does not
# either, so in the simulation this tree flies until the battery runs out (a finding, see docs/algorithm.md).
version: 1
name: paper-heat
description: The authors' heat-seeking flight script as a tree (raw reading vs window mean, blocking manoeuvres).

sensor: heat
world: sim

scenario:               # the paper's heat arena, as trees/heat.yaml
  arena: [3.6, 2.2]
  source: [2.9, 1.1]
  start_distance: [1.2, 1.8]
  success_radius: 0.5
  random_obstacles: {count: 2, size: [0.1, 0.2], placement: path, clearance: 0.5, gap: 0.7, wall_gap: 0.3,
                     passage: 0.4}

run:
  tick_hz: 100          # the script decided as soon as a manoeuvre ended; its action log is timed to 10 ms
  max_time: 420         # the sim world's battery (6 min airborne) lands it first

parameters:             # the script's constants (per-flight differences: trees/paper-flights/)
  stop_threshold: 30.0  # max_temp, degC, on the raw reading
  window: 30            # num_samples: the mean of the last 30 readings, the latest included
  fwd_velocity: 0.2     # forward_vel, m/s: runs, the end of tumbles and avoidances
  run_time: 1.0         # s
  settle_time: 3.0      # wait_time: stop and wait 3 s after every run
  obst_threshold: 0.35  # obst_dist_thresh 350 mm: avoid if any beam reads at or under it
  strafe_velocity: 0.1  # m/s
  strafe_time: 1.0      # s
  ao_angle: 20.0        # turn_deg after strafing
  ao_time: 0.5          # s forward at the end of an avoidance
  tumble_time: 0.5      # s forward after the tumble's turn
  max_angle: 180.0      # tumble angle U(0, 180) deg
  turn_rate: 72.0       # MotionCommander's default turn rate, deg/s

tree:
  Sequence:
    name: mission
    memory: true
    children:
      - TakeOff: {height: 0.3, climb_velocity: 0.2}   # MotionCommander(default_height=0.3) at its 0.2 m/s
      - Repeat:
          name: control loop    # the script's while loop
          num_success: -1
          child:
            Selector:
              name: one decision
              memory: true      # blocking: a manoeuvre runs to its end before anything is checked again
              children:
                - Sequence:
                    name: at the maximum?
                    memory: true
                    children: [ReadingAbove, SourceDeclared]   # the while condition: stop and land
                - Sequence:
                    name: obstacle?
                    memory: true
                    children: [AnyBeamWithin, PaperAvoid]
                - Sequence:
                    name: rising?
                    memory: true
                    children: [RawAboveMean, Run, Settle]      # run, then mc.stop() and sleep(3)
                - PaperTumble
