# Heat seeking with a heading probe (klinotaxis): trees/heat-tuned.yaml, but where the signal has not
# improved, the drone samples four headings instead of tumbling at random: it flies the four sides of a
# small square (turn 90 deg, run, settle, read), then turns to face the corner that read the best and runs
# that way. A bt-seek strategy, not the paper's (docs/strategies.md).
#
#   bt-seek run trees/heat-probe.yaml --seed 5
#
# Everything else is heat-tuned.yaml's: the same scenario, sensor, declaration, avoidance and runs.
version: 1
name: heat-probe
description: heat-tuned.yaml, but an unimproved decision probes four headings on a small square and takes the best, instead of a random tumble.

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
  arrive_radius: 0.1    # m: a probe corner this close counts as here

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
            Selector:
              name: seek loop
              memory: false               # reactive: re-check the higher-priority branches every tick
              children:
                - Sequence:
                    name: at source?
                    children:
                      - SignalRisen       # filtered temperature >= its lowest so far + stop_rise
                      - SourceDeclared    # declare, stop and land; the run ends
                - Sequence:
                    name: avoid
                    memory: true          # once avoiding, finish the strafe and turn (ao_time)
                    children:
                      - ObstacleNear      # min(front, back, left, right) < obst_threshold
                      - AvoidObstacle
                - Selector:
                    name: run or tumble
                    memory: true          # one decision, carried out to the end unless pre-empted
                    children:
                      - Sequence:
                          name: improving
                          memory: true
                          children:
                            - SignalImproved   # better than at the previous decision?
                            - Run              # forward at fwd_velocity for run_time
                            - Settle           # hover settle_time for the sensor to catch up
                      - Sequence:
                          name: probing
                          memory: true
                          children:
                            - Repeat:
                                name: probe legs       # the four sides of a square, back to the start
                                num_success: 4
                                child:
                                  Sequence:
                                    name: probe leg
                                    memory: true
                                    children:
                                      - TurnBy: {name: probe turn, turn_angle: 90.0}
                                      - Run: {name: probe run, run_time: 1.0}
                                      - Settle: {name: probe settle}
                                      - ProbeMark       # the filtered reading at this corner
                            - FaceProbeBest    # face the best corner (or away from the worst)
                            - Run:
                                name: run after probe
                            - Settle:
                                name: settle after probe
                      - Sequence:
                          name: tumbling        # no corner away from here: a random tumble
                          memory: true
                          children:
                            - Tumble           # else turn a random 0-180 deg left or right,
                            - Run:             # then run that way, so the next decision
                                name: run after tumble   # compares the new heading
                            - Settle:
                                name: settle after tumble
