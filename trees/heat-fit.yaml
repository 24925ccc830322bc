# Heat seeking by estimating the fire: trees/heat-return.yaml, and every reading, with the pose estimate
# where it was read, goes into a least-squares fit of the field's exponential decay from each cell of a
# grid; where the fit has an estimate away from here, the drone heads for it instead of tumbling. A
# bt-seek strategy, not the paper's (docs/strategies.md).
#
#   bt-seek run trees/heat-fit.yaml --seed 5
#
# Everything else is heat-return.yaml's.
version: 1
name: heat-fit
description: heat-return.yaml, heading for the fire the fit of the field's decay to the readings along the path estimates.

sensor: heat            # HDC2010 temperature, degC, 5 Hz (bt-seek list --params shows its options)
world: sim              # pymunk simulation; on the drone: --world crazyflie

scenario:               # the paper's heat arena: about 8 m^2, 2-3 obstacles in the robot's path
  arena: [3.6, 2.2]     # width, height (m), walled: about 8 m^2
  source: [2.9, 1.1]    # the fire (x, y, m)
  start_distance: [1.2, 1.8]   # start this far from the fire (the logged flights: 1.1-1.7 m), seeded
  success_radius: 0.5   # a declaration this close to the fire counts as found
  random_obstacles:
    count: 2
    size: [0.1, 0.2]    # radius range (m)
    placement: path     # near the straight line from start to fire
    clearance: 0.5      # keep-out around the fire and the start (m)
    gap: 0.7            # least free space between two obstacles (m)
    wall_gap: 0.3       # ... and between an obstacle and a wall
    passage: 0.4        # keep only layouts with a route this clear of everything from start to
                        # source: above obst_threshold (0.35 m), or avoidance closes it

run:
  tick_hz: 10
  max_time: 420         # simulated seconds; the sim world's battery (6 min airborne) lands it first

parameters:             # Table I (heat seeking) but two, shared by every node that takes them
  stop_rise: 5.0        # degC the filtered reading must rise above its lowest value in this flight
                        # (Table I's absolute 13 C lay below four of the five logged take-off
                        # readings); chosen from 4.5/5.0/5.5 on seeds 0-199 (docs/results.md)
  fwd_velocity: 0.26    # m/s (heat.yaml: 0.3; Table I: 0.2), tuned
  run_time: 2.5         # s (heat.yaml and Table I: 1.0), tuned
  settle_time: 3.0      # s hover after each run: the sensor lags (paper: "stop for 3 sec")
  ao_time: 0.5          # s strafing away from an obstacle
  ao_angle: 20.0        # deg turned away afterwards
  obst_threshold: 0.35  # m
  window: 5             # samples in the moving average (heat.yaml and the paper: 30), tuned
  lost_drop: 1.0        # degC below the best filtered reading so far: the signal is lost
  arrive_radius: 0.3    # m: a return ends this close to the remembered point, and an estimate this close is here
  fit_model: exp        # the field's shape: exp(-d / fit_length)
  fit_length: 0.5       # m: the decay length the fitted world ships with (the flights allow 0.3-0.68)
  grid_half: 3.0        # m: candidate positions within 3 m of the first reading, either way
  grid_cells: 24        # per side: cells of 0.25 m
  min_samples: 25       # readings (5 s) before the estimate is used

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
                            - SignalRisen     # filtered temperature >= its lowest so far + stop_rise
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
                            - SignalLost      # filtered temperature < best so far - lost_drop (once per best)
                            - ReturnToBest    # fly back by odometry to where the best was read
                            - Settle:
                                name: settle at best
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
                                  - Settle         # hover settle_time for the sensor to catch up
                            - Sequence:
                                name: towards the estimate
                                memory: true
                                children:
                                  - FaceEstimate   # face the best-fitting cell (fails near it, or without one)
                                  - Run:
                                      name: run to estimate
                                  - Settle:
                                      name: settle after estimate
                            - Sequence:
                                name: tumbling
                                memory: true
                                children:
                                  - Tumble         # else turn a random 0-180 deg left or right,
                                  - Run:           # then run that way, so the next decision
                                      name: run after tumble   # compares the new heading
                                  - Settle:
                                      name: settle after tumble
