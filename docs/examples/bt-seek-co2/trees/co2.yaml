# Seek a CO2 source with the example plugin's sensor:
#   pip install -e docs/examples/bt-seek-co2 && bt-seek run docs/examples/bt-seek-co2/trees/co2.yaml
# The SCD30 reads only every 2 s, so runs last 2 s and the filter averages 3 readings.
version: 1
name: co2
sensor: co2
world: sim
scenario:
  arena: [6.0, 6.0]
  source: [3.0, 3.0]
  start_distance: [2.0, 2.5]
  success_radius: 0.6
  random_obstacles: {count: 3, size: [0.15, 0.3], clearance: 0.6, gap: 0.8, passage: 0.45}
run: {tick_hz: 10, max_time: 900}
parameters:
  stop_threshold: 1600.0  # ppm, about 0.4 m from the source
  fwd_velocity: 0.2
  run_time: 2.0
  ao_time: 0.5
  ao_angle: 20.0
  obst_threshold: 0.35
  window: 3
tree:
  Sequence:
    name: mission
    memory: true
    children:
      - TakeOff
      - Repeat:                 # seek again after every run or tumble
          name: keep seeking
          num_success: -1       # forever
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
                      - Sequence:
                          name: tumbling
                          memory: true
                          children: [Tumble, {Run: {name: run after tumble}}]
