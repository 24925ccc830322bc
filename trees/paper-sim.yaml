# A replica of the authors' PyGame simulator (paper, section II), to compare with its Table II.
#
#   bt-seek run trees/paper-sim.yaml
#   bt-seek sweep trees/paper-sim.yaml --episodes 30 --grid obst_threshold=0.2,0.4,0.8,1.0 --out sweeps/table2
#
# Units: 1 pixel = 1 cm. Their 700 x 700 px arena is 7 x 7 m with the light in the centre, 5 discs
# of 40-120 px (radius 0.2-0.6 m), starts 353.6 px (3.536 m) from the light, noiseless sensors
# with full-range beams, and a robot without inertia. Table I's simulation column: fwd_velocity
# 90 px/s = 0.9 m/s, run_time 10 ms, ao_time 100 ms, ao_angle 0.1 deg, obst_threshold 40 px.
# Their loop ran every 10 ms, so this tree ticks at 100 Hz. Their turns take one step; ours are
# capped at 720 deg/s. Their robot was a point; ours is the Crazyflie's 112 mm disc.
version: 1
name: paper-sim
description: The authors' simulator, in metres (1 px = 1 cm), with Table I's simulation parameters.

sensor:
  type: light
  k: 10.0               # inverse square, no height: 1e4 at r = 3.2 cm (their stop_threshold 10^4)
  h: 0.0
  ambient: 0.0
  rel_noise: 0.0        # noiseless
  rate_hz: 100          # a reading every step, as their simulation read it
  quantise: false       # an ideal sensor: their intensities were floats
world:
  type: sim
  physics_hz: 100
  velocity_tau: 0.0     # their robot moves at its commanded speed at once
  yaw_tau: 0.0
  range_max: 10.0       # "full range for the entire arena"
  beam_fov: 0.0         # a single ray per beam
  range_hz: 100
  range_noise: 0.0
  sensor_noise: 0.0

scenario:
  arena: [7.0, 7.0]
  source: [3.5, 3.5]
  start_distance: [3.5355, 3.5355]
  success_radius: 0.15
  random_obstacles:
    count: 5
    size: [0.2, 0.6]
    placement: uniform
    clearance: 0.3
    gap: 0.1

run:
  tick_hz: 100
  max_time: 300

parameters:
  stop_threshold: 10000.0
  fwd_velocity: 0.9
  run_time: 0.01
  ao_time: 0.1
  ao_angle: 0.1
  obst_threshold: 0.4
  turn_rate: 720.0
  turn_gain: 100.0      # turn at full rate almost to the heading
  window: 1             # their simulation compared raw readings

tree:
  Sequence:
    name: mission
    memory: true
    children:
      - TakeOff: {height: 0.3, climb_velocity: 2.0}
      - Repeat:                         # the seek loop succeeds after every run, tumble or avoid:
          name: keep seeking            # start it again, until a branch ends the mission
          num_success: -1               # forever (BehaviorTree.CPP: Repeat num_cycles=-1)
          child:
            Selector:
              name: seek loop
              children:
                - Sequence: {name: 'at source?', children: [SignalAbove, SourceDeclared]}
                - Sequence: {name: avoid, memory: true, children: [ObstacleNear, AvoidObstacle]}
                - Selector:
                    name: run or tumble
                    memory: true
                    children:
                      - Sequence: {name: improving, memory: true, children: [SignalImproved, Run]}
                      - Tumble
