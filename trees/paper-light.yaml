# The paper's light seeking as the authors flew it: their light flight script, detail for detail.
#
#   bt-seek run trees/paper-heat.yaml                                    # in the simulation
#   bt-seek run trees/paper-heat.yaml --world replay --log ../shared/seed-data/light/trial1 \
#       --params trees/paper-flights/light-trial1.yaml                    # decision by decision against a flight
#
# Their script is a blocking loop: while the latest raw reading is under the maximum, avoid if any
# beam reads at or under the threshold, else run (1 s forward, no stop) if the raw reading is above
# the mean of the last 10 readings (the latest included), else tumble. Nothing is checked while a
# manoeuvre lasts: the decision Selector has memory. Every difference from bt-seek's own
# trees/light.yaml is in docs/algorithm.md. The script's 800 lux maximum is kept: the logged
# flights peaked at 234 and 384 lux (the operators ended them by hand).
version: 1
name: paper-light
description: The authors' light-seeking flight script as a tree (raw reading vs window mean, blocking manoeuvres).

sensor: light
world: sim

scenario:               # the paper's light arena, as trees/light.yaml
  arena: [3.6, 2.2]     # width, height (m), walled
  source: [2.9, 1.1]    # the light (x, y, m)
  start_distance: [1.5, 2.0]   # start this far from the light, at a random free place (seeded)
  success_radius: 0.5   # a declaration this close to the light counts as found
  random_obstacles:
    count: 2
    size: [0.1, 0.2]    # radius range (m)
    placement: path     # near the straight line from start to light
    clearance: 0.6      # keep-out around the light and the start (m)
    gap: 1.1            # least free space between two obstacles (m)
    wall_gap: 0.3       # ... and between an obstacle and a wall
    passage: 0.55       # keep only layouts with a route this clear of everything from start to
                        # source: above obst_threshold (0.5 m), or avoidance closes it

run:
  tick_hz: 100          # the script decided as soon as a manoeuvre ended; its action log is timed to 10 ms
  max_time: 420         # the sim world's battery (6 min airborne) lands it first

parameters:             # the script's constants (per-flight differences: trees/paper-flights/)
  stop_threshold: 800.0 # max_intensity, lux, on the raw reading
  window: 10            # num_samples: the mean of the last 10 readings, the latest included
  fwd_velocity: 0.1     # forward_vel, m/s: runs, the end of tumbles and avoidances
  run_time: 1.0         # s
  obst_threshold: 0.5   # obst_dist_thresh 500 mm: avoid if any beam reads at or under it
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
                    children: [RawAboveMean, Run]              # run; the light script had no stop
                - PaperTumble
