# Baseline for sweeps: a random walk that ignores the signal (tumble, run, settle; declares at the threshold).
# Same arena, sensor, parameters and obstacle avoidance as trees/heat.yaml; only the seek branch differs.
version: 1
name: heat-random-walk
description: a random walk that ignores the signal (tumble, run, settle; declares at the threshold).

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

parameters:             # Table I (heat seeking), shared by every node that takes them
  stop_rise: 5.0        # degC above the lowest filtered reading of the flight, as trees/heat.yaml
  fwd_velocity: 0.3     # m/s, as trees/heat.yaml
  run_time: 1.0         # s
  settle_time: 3.0      # s hover after each run: the sensor lags (paper: "stop for 3 sec")
  ao_time: 0.5          # s strafing away from an obstacle
  ao_angle: 20.0        # deg turned away afterwards
  obst_threshold: 0.35  # m
  window: 30            # samples in the moving average (paper: 30 for heat)

tree:
  Sequence:
    name: mission
    memory: true
    children:
      - TakeOff: {height: 0.3}
      - Repeat:                         # the seek loop succeeds after every run, tumble or avoid:
          name: keep seeking            # start it again, until a branch ends the mission
          num_success: -1               # forever (BehaviorTree.CPP: Repeat num_cycles=-1)
          child:
            Selector:
              name: seek loop
              children:
                - Sequence: {name: 'at source?', children: [SignalRisen, SourceDeclared]}
                - Sequence: {name: avoid, memory: true, children: [ObstacleNear, AvoidObstacle]}
                - Sequence:
                    name: wander
                    memory: true
                    children: [Tumble, Run, Settle]
