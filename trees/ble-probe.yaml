# BLE seeking with a heading probe and longer averaging: trees/ble.yaml, but where the RSSI has not
# improved, the drone samples four headings instead of tumbling at random: it flies the four sides of a
# 4 m square, hovering at each corner while a 3 s moving average settles, then turns to face the corner
# that read the best and runs that way. A bt-seek strategy, not the paper's (docs/strategies.md).
#
#   bt-seek run trees/ble-probe.yaml --seed 5
#
# Everything else is ble.yaml's: the same field, sensor, declaration, avoidance and runs.
version: 1
name: ble-probe
description: ble.yaml, but an unimproved decision probes four headings on a 4 m square, each averaged for 3 s, and takes the best.

sensor:
  type: ble_rssi        # mean RSSI (dBm) of received advertisements, 2 readings a second
  board: dev_board      # the smartphone-size transmitter measured in the paper (or small_board)
  window: 1.0           # s of packets averaged per reading
world: sim

scenario:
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
  window: 6             # a 3 s moving average (ble.yaml: 1, the latest reading)
  settle_time: 3.0      # s hovering at each probe corner while the average settles
  arrive_radius: 0.5    # m: a probe corner this close counts as here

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
                                      - Run: {name: probe run, run_time: 4.0}
                                      - Settle: {name: probe settle}
                                      - ProbeMark       # the filtered reading at this corner
                            - FaceProbeBest    # face the best corner (or away from the worst)
                            - Run:
                                name: run after probe
                      - Sequence:
                          name: tumbling        # no corner away from here: a random tumble
                          memory: true
                          children:
                            - Tumble           # else turn a random 0-180 deg left or right,
                            - Run:             # then run that way, so the next decision
                                name: run after tumble   # compares the new heading
