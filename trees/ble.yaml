# BLE seeking: find a Bluetooth transmitter by run-and-tumble on its received signal strength.
#
#   bt-seek run trees/ble.yaml
#   bt-seek run trees/ble.yaml --set sensor.board=small_board     # the insect-scale transmitter
#
# Outdoors, over tens of metres: the drone flies faster and runs longer than indoors, and
# compares the mean RSSI of the advertisements received in the last second, at the end of each
# 4 s run, with that at the end of the previous one. Shadowing (2 dB over about 3 m) tilts the
# field by 0.69 dB/m (sd), as much as the path loss does at 10 m (0.58 dB/m) and twice as much at
# 20 m, so a run must outlast the shadowing's correlation length, and a longer moving average
# only blurs the two ends of a run together. Chosen on tuning seeds 0-49 from 3/4 s runs and -65/-66.5 dBm. The packet
# detection rate (sensor: ble_rate) also gives a gradient, but only beyond about 20 m, where
# packets start to be lost; near the transmitter it saturates. Format: docs/tree-files.md.
version: 1
name: ble
description: Bluetooth seeking in an open field with a few trees, on windowed RSSI.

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
  window: 1             # the latest reading (itself the mean RSSI of a second of packets)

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
                          name: tumbling
                          memory: true
                          children:
                            - Tumble           # else turn a random 0-180 deg left or right,
                            - Run:             # then run that way, so the next decision
                                name: run after tumble   # compares the new heading
