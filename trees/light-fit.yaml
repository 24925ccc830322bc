# Light seeking by estimating the light: trees/light-return.yaml, and every reading, with the pose estimate
# where it was read, goes into a least-squares fit of the light's inverse square from each cell of a grid;
# where the fit has an estimate away from here, the drone heads for it instead of tumbling. A bt-seek
# strategy, not the paper's (docs/strategies.md).
#
#   bt-seek run trees/light-fit.yaml --seed 5
#
# Everything else is light-return.yaml's.
version: 1
name: light-fit
description: light-return.yaml, heading for the light the inverse-square fit of the readings along the path estimates.

sensor: light           # BH1750 light intensity, lux, every 120 ms (bt-seek list --params shows its options)
world: sim              # pymunk simulation; on the drone: --world crazyflie

scenario:               # the paper's light arena: about 8 m^2, 2-3 obstacles in the robot's path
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
  tick_hz: 10
  max_time: 420         # simulated seconds; the sim world's battery (6 min airborne) lands it first

parameters:             # Table I (light seeking), shared by every node that takes them
  stop_rise: 250.0      # lux the filtered reading must rise above its lowest value in this flight
                        # (about 0.45 m from this source; chosen on seeds 0-59 from 200/250/300,
                        # docs/results.md; the logged flights peaked at 234 and 384 lux)
  fwd_velocity: 0.1     # m/s
  run_time: 1.0         # s
  ao_time: 2.0          # s strafing away from an obstacle
  ao_angle: 20.0        # deg turned away afterwards
  obst_threshold: 0.5   # m
  window: 10            # samples in the moving average (paper: 10 for light)
  lost_drop: 20.0       # lux below the best filtered reading so far: the signal is lost
  arrive_radius: 0.3    # m: a return ends this close to the remembered point, and an estimate this close is here
  fit_model: inverse    # the field's shape: 1 / (d^2 + h^2), a light h above the sensor's plane
  fit_length: 0.19      # m: h, the light's height the sensor's calibration gives (docs/sensors.md)
  grid_half: 3.0        # m: candidate positions within 3 m of the first reading, either way
  grid_cells: 24        # per side: cells of 0.25 m
  min_samples: 20       # readings before the estimate is used

tree:
  Sequence:
    name: mission
    memory: true                      # take off once, then seek
    children:
      - TakeOff: {height: 0.3}
      - Repeat:                         # the seek loop succeeds after every run, tumble or avoid:
          name: keep seeking            # start it again, until a branch ends the mission
          num_success: -1               # forever (BehaviorTree.CPP: Repeat num_cycles=-1)
          child:
            Sequence:
              name: sense and seek
              memory: false             # the fit sees every tick's reading, then the loop decides
              children:
                - FitSource             # each reading, and where it was read, into the fit
                - Selector:
                    name: seek loop
                    memory: false         # reactive: re-check the higher-priority branches every tick
                    children:
                      - Sequence:
                          name: at source?
                          children:
                            - SignalRisen     # filtered light >= its lowest so far + stop_rise
                            - SourceDeclared  # declare, stop and land; the run ends
                      - Sequence:
                          name: avoid
                          memory: true        # once avoiding, finish the strafe and turn (ao_time)
                          children:
                            - ObstacleNear    # min(front, back, left, right) < obst_threshold
                            - AvoidObstacle
                      - Sequence:
                          name: lost?
                          memory: true        # once returning, fly all the way back, then search from there
                          children:
                            - SignalLost      # filtered light < best so far - lost_drop (once per best)
                            - ReturnToBest    # fly back by odometry to where the best was read
                            - Tumble:         # a new heading from the best point: the local search
                                name: tumble at best
                      - Selector:
                          name: run, head or tumble
                          memory: true        # one decision, carried out to the end unless pre-empted
                          children:
                            - Sequence:
                                name: improving
                                memory: true
                                children:
                                  - SignalImproved # better than at the previous decision?
                                  - Run            # forward at fwd_velocity for run_time
                            - Sequence:
                                name: towards the estimate
                                memory: true
                                children:
                                  - FaceEstimate   # face the best-fitting cell (fails near it, or without one)
                                  - Run:
                                      name: run to estimate
                            - Sequence:
                                name: tumbling
                                memory: true
                                children:
                                  - Tumble         # else turn a random 0-180 deg left or right,
                                  - Run:           # then run that way, so the next decision
                                      name: run after tumble   # compares the new heading
