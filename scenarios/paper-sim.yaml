description: The authors' PyGame arena at 1 px = 1 cm, with noiseless full-range sensing (use with trees/paper-sim.yaml).
scenario:
  arena: [7.0, 7.0]
  source: [3.5, 3.5]
  start_distance: [3.5355, 3.5355]
  success_radius: 0.15
  random_obstacles: {count: 5, size: [0.2, 0.6], placement: uniform, clearance: 0.3, gap: 0.1}
world:
  sensor_noise: 0.0
  range_noise: 0.0
  beam_fov: 0.0
  range_max: 10.0
