description: plume-open with four random obstacles (0.1-0.25 m) between the start and the leak; they hold the puffs back and shadow the plume behind them (docs/plumes.md).
scenario:
  arena: [10.0, 6.0]
  source: [1.5, 3.0]
  start_distance: [2.0, 5.0]
  start_bearing: [-20.0, 20.0]
  success_radius: 0.5
  random_obstacles:
    count: 4
    size: [0.1, 0.25]
    placement: path
    clearance: 0.5
    gap: 0.7
    wall_gap: 0.3
    passage: 0.4
sensor:
  wind_speed: 0.5
  wind_dir: 0.0
  upwind_m: 1.5
  downwind_m: 8.5
  half_width_m: 3.0
