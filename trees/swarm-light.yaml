# A swarm seeking a light together (bt-seek's, not the paper's): light.yaml's run-and-tumble on each of
# three drones, which share their best rise over the radio and fly to a teammate's best when it beats
# their own by team_margin (the shared best, as swarm-heat.yaml). light.yaml with scenario.drones: 3 is the
# same three drones searching alone: the baseline (docs/swarms.md). team_margin was set once, to a fifth of
# stop_rise, and not tuned.
#
#   bt-seek run trees/swarm-light.yaml
#
version: 1
name: swarm-light
description: Three drones seek a light by light.yaml's run-and-tumble, each flying to a teammate's shared best when it beats its own.

sensor: light           # BH1750 light intensity, lux, every 120 ms (bt-seek list --params shows its options)
world: sim              # pymunk simulation; on the drone: --world crazyflie

scenario:               # the paper's light arena: about 8 m^2, 2-3 obstacles in the robot's path
  drones: 3             # each with its own copy of the tree; drone 0 starts where light.yaml's one drone does
  drone_spacing: 0.5    # the least distance between two starts (m)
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
  team_margin: 50.0     # lux a teammate's best rise must beat this drone's own by to be joined
  max_age: 3.0          # s: an older packet is not acted on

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
                      - SignalRisen       # filtered light >= its lowest so far + stop_rise
                      - SourceDeclared    # declare, stop and land; the run ends
                - Sequence:
                    name: avoid
                    memory: true          # once avoiding, finish the strafe and turn (ao_time)
                    children:
                      - ObstacleNear      # min(front, back, left, right) < obst_threshold
                      - AvoidObstacle
                - Sequence:
                    name: join the best?
                    children:             # reactive: keep the best every tick, join while a teammate's is better
                      - ShareBest         # this drone's best rise and where; shared over the radio
                      - TeamBetter        # a teammate's fresh shared best is above ours by team_margin, and away
                      - JoinTeamBest      # fly there at fwd_velocity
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
                      - Sequence:
                          name: tumbling
                          memory: true
                          children:
                            - Tumble           # else turn a random 0-180 deg left or right,
                            - Run:             # then run that way, so the next decision
                                name: run after tumble   # compares the new heading
