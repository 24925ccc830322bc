description: A 10 x 10 m room with obstacles covering about 10 % of its floor, source in the centre.
scenario:
  arena: [10.0, 10.0]
  source: [5.0, 5.0]
  start_distance: [3.5, 4.5]
  success_radius: 0.5
  random_obstacles: {cover: 0.10, size: [0.15, 0.4], placement: uniform, clearance: 0.6, gap: 0.3,
                     passage: 0.45}
