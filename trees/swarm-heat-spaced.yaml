# A swarm seeking heat together and keeping apart (bt-seek's, not the paper's): swarm-heat.yaml's
# shared best, and each drone shares where it is and moves away from a teammate closer than spacing,
# so that two drones do not search the same ground or meet. heat.yaml with scenario.drones: 3 is the
# same three drones searching alone: the baseline (docs/swarms.md).
#
#   bt-seek run trees/swarm-heat-spaced.yaml          # simulation, seed 0: summary.png draws every path
#   bt-seek run trees/swarm-heat-spaced.yaml --set spacing=0.8
#
# The first drone to declare ends the mission: the others land. Format: docs/tree-files.md.
version: 1
name: swarm-heat-spaced
description: Three drones seek a fire by heat.yaml's run-and-tumble and the shared best, each moving away from a teammate closer than spacing.

sensor: heat            # HDC2010 temperature, degC, 5 Hz (bt-seek list --params shows its options)
world: sim              # pymunk simulation; on the drone: --world crazyflie

scenario:               # the paper's heat arena: about 8 m^2, 2-3 obstacles in the robot's path
  drones: 3             # each with its own copy of the tree; drone 0 starts where heat.yaml's one drone does
  drone_spacing: 0.5    # the least distance between two starts (m)
  radio:                # the Crazyflie's peer-to-peer packets: broadcast, 60 bytes, no guarantee
    loss: 0.0           # the chance a packet is lost, for each receiver apart
    range_m: 20.0
    latency_s: 0.005
    budget_hz: 20.0     # packets a second a drone may send (one a tick here)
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
  fwd_velocity: 0.3     # m/s (Table I: 0.2; at 0.2, 8 of 60 tuning seeds ran out of battery)
  run_time: 1.0         # s
  settle_time: 3.0      # s hover after each run: the sensor lags (paper: "stop for 3 sec")
  ao_time: 0.5          # s strafing away from an obstacle
  ao_angle: 20.0        # deg turned away afterwards
  obst_threshold: 0.35  # m
  window: 30            # samples in the moving average (paper: 30 for heat)
  team_margin: 0.5      # degC a teammate's best must beat this drone's own by to be joined
  max_age: 3.0          # s: an older packet is not acted on
  spacing: 0.5          # m: a teammate closer than this is moved away from, this far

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
                - Sequence:
                    name: keep apart?
                    children:             # reactive: share where this drone is every tick
                      - SharePlace        # where this drone is; shared over the radio
                      - TeamTooClose      # a teammate's fresh shared place is closer than spacing
                      - MoveApart         # fly spacing farther from it at fwd_velocity
                - Sequence:
                    name: join the best?
                    children:             # reactive: keep the best every tick, join while a teammate's is better
                      - ShareBest         # this drone's best reading and where; shared over the radio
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
                            - Settle           # hover settle_time for the sensor to catch up
                      - Sequence:
                          name: tumbling
                          memory: true
                          children:
                            - Tumble           # else turn a random 0-180 deg left or right,
                            - Run:             # then run that way, so the next decision
                                name: run after tumble   # compares the new heading
                            - Settle:
                                name: settle after tumble
