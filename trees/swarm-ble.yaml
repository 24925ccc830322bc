# A swarm seeking a Bluetooth transmitter together (bt-seek's, not the paper's): ble.yaml's run-and-tumble
# on each of three drones, which share their best rise over the radio and fly to a teammate's best when it
# beats their own by team_margin (the shared best, as swarm-heat.yaml). ble.yaml with scenario.drones: 3 is the
# same three drones searching alone: the baseline (docs/swarms.md). team_margin was set once, to 3 dB (above
# the field's 2 dB shadowing), and not tuned.
#
#   bt-seek run trees/swarm-ble.yaml
#
version: 1
name: swarm-ble
description: Three drones seek a BLE transmitter by ble.yaml's run-and-tumble, each flying to a teammate's shared best when it beats its own.

sensor:
  type: ble_rssi        # mean RSSI (dBm) of received advertisements, 2 readings a second
  board: dev_board      # the smartphone-size transmitter measured in the paper (or small_board)
  window: 1.0           # s of packets averaged per reading
world: sim

scenario:
  drones: 3             # each with its own copy of the tree; drone 0 starts where ble.yaml's one drone does
  drone_spacing: 2.0    # the least distance between two starts (m)
  arena: [70.0, 70.0]   # an open field (m), fenced
  source: [35.0, 35.0]  # the transmitter
  start_distance: [10.0, 20.0]  # from 20-30 m, shadowing (2 dB over ~3 m) makes a battery
                                # too short for many starts
  success_radius: 5.0
  random_obstacles:     # a few trees
    count: 6
    size: [0.3, 1.0]
    placement: uniform
    clearance: 5.0
    gap: 3.0

run:
  tick_hz: 10
  max_time: 420         # the sim world's battery (6 min airborne) lands it first

parameters:
  stop_threshold: -65.0 # dBm, filtered (about 2.5 m from the dev board, before shadowing)
  fwd_velocity: 1.0     # m/s
  run_time: 4.0         # s
  ao_time: 1.0          # s
  ao_angle: 30.0        # deg
  obst_threshold: 1.0   # m
  window: 1             # the latest reading (itself the mean RSSI of a second of packets)
  team_margin: 3.0      # dB a teammate's best rise must beat this drone's own by to be joined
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
                      - SignalAbove       # filtered RSSI >= stop_threshold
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
