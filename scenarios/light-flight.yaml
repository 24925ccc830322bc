description: The paper's light-seeking arena, about 8 m^2, 2 obstacles in the path, calibrated noise.
scenario:
  arena: [3.6, 2.2]
  source: [2.9, 1.1]
  start_distance: [1.5, 2.0]
  success_radius: 0.5
  random_obstacles: {count: 2, size: [0.1, 0.2], placement: path, clearance: 0.6, gap: 1.1, wall_gap: 0.3,
                     passage: 0.55}
