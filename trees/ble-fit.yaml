# BLE seeking by estimating the source: every reading, with the pose estimate where it was read, goes into a
# least-squares fit of the log-distance path loss from each cell of a grid (the exponent the sensor's
# calibration gives, the transmit power fitted); the drone heads for the best-fitting cell, and runs and tumbles as
# ble.yaml does once it is near it. The fit averages the shadowing out along the whole path, where
# run-and-tumble compares two readings. A bt-seek strategy, not the paper's (docs/strategies.md).
#
#   bt-seek run trees/ble-fit.yaml --seed 5
#
# Everything else is ble.yaml's: the same field, sensor, declaration, avoidance and runs.
version: 1
name: ble-fit
description: ble.yaml, heading for the source the path-loss fit of the readings along the path estimates.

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
  stop_threshold: -64.0 # dBm, filtered (ble.yaml: -65 on the latest reading); chosen with window on seeds 0-199
  fwd_velocity: 1.0     # m/s
  run_time: 4.0         # s
  ao_time: 1.0          # s
  ao_angle: 30.0        # deg
  obst_threshold: 1.0   # m
  window: 4             # a 2 s moving average for the declaration (ble.yaml: 1, the latest reading)
  fit_model: log        # the field's shape: log-distance path loss
  fit_slope: 13.3       # dB per decade of distance: 10 n, the dev board's fitted exponent (docs/sensors.md)
  grid_half: 25.0       # m: candidate positions within 25 m of the first reading, either way
  grid_cells: 24        # per side: cells of about 2.1 m
  min_samples: 10       # readings (5 s) before the estimate is used
  arrive_radius: 3.0    # m: within this of the estimate, run and tumble as ble.yaml does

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
                - FitSource             # each reading, and where it was read, into the path-loss fit
                - Selector:
                    name: seek loop
                    memory: false         # reactive: re-check the higher-priority branches every tick
                    children:
                      - Sequence:
                          name: at source?
                          children:
                            - SignalAbove     # filtered RSSI >= stop_threshold
                            - SourceDeclared  # declare, stop and land; the run ends
                      - Sequence:
                          name: avoid
                          memory: true        # once avoiding, finish the strafe and turn (ao_time)
                          children:
                            - ObstacleNear    # min(front, back, left, right) < obst_threshold
                            - AvoidObstacle
                      - Selector:
                          name: head, run or tumble
                          memory: true        # one decision, carried out to the end unless pre-empted
                          children:
                            - Sequence:
                                name: towards the estimate
                                memory: true
                                children:
                                  - FaceEstimate   # face the best-fitting cell (fails near it, or without one)
                                  - Run:
                                      name: run to estimate
                            - Sequence:
                                name: improving
                                memory: true
                                children:
                                  - SignalImproved # better than at the previous decision?
                                  - Run            # forward at fwd_velocity for run_time
                            - Sequence:
                                name: tumbling
                                memory: true
                                children:
                                  - Tumble         # else turn a random 0-180 deg left or right,
                                  - Run:           # then run that way
                                      name: run after tumble
