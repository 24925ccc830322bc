description: A 30 x 30 m open field with a few trees and the transmitter in the middle (use with the BLE sensors).
scenario:
  arena: [30.0, 30.0]
  source: [15.0, 15.0]
  start_distance: [10.0, 13.0]
  success_radius: 5.0
  random_obstacles: {count: 4, size: [0.3, 0.8], placement: uniform, clearance: 4.0, gap: 3.0}
