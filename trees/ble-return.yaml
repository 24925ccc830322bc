# BLE seeking with return-to-best: trees/ble.yaml, and when the filtered RSSI has fallen lost_drop below
# the best it has read, the drone flies back by odometry to where it read the best, then searches from
# there (a tumble, a run). A bt-seek strategy, not the paper's (docs/strategies.md).
#
#   bt-seek run trees/ble-return.yaml --seed 5
#
# Everything else is ble.yaml's: the same field, sensor, declaration, avoidance and runs.
version: 1
name: ble-return
description: ble.yaml, and when the signal is lost, a flight back by odometry to the best reading, then a local search.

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
  lost_drop: 4.0        # dB below the best filtered RSSI so far: the signal is lost (shadowing: 2 dB)
  arrive_radius: 0.5    # m: a return ends this close to the remembered point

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
                    name: lost?
                    memory: true          # once returning, fly all the way back, then search from there
                    children:
                      - SignalLost        # filtered signal < best so far - lost_drop (once per best)
                      - ReturnToBest      # fly back by odometry to where the best was read
                      - Tumble:           # a new heading from the best point: the local search
                          name: tumble at best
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
