description: The authors' PyGame arena of their 20 saved rollouts (seed 0), at 1 px = 1 cm (use with trees/authors-sim.yaml).
scenario:
  arena: [7.0, 7.0]
  source: [3.5, 3.5]
  start: [1.0, 6.0]
  start_yaw: 286.479
  success_radius: 0.05
  obstacles:
    - disc: [4.74, 0.85, 0.44]
    - disc: [5.59, 5.33, 0.36]
    - disc: [3.55, 5.33, 0.45]
    - disc: [6.39, 2.65, 0.42]
    - disc: [1.94, 3.40, 0.52]
