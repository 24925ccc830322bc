# The authors' PyGame simulator, reproduced in its own terms, to set beside their Table II.
#
#   bt-seek run trees/authors-sim.yaml
#   bt-seek sweep trees/authors-sim.yaml --first-seed 10000 --episodes 200 --out sweeps/authors
#   python bench/authors_sim.py          # against their 20 saved rollouts (seed-data/light_simulation)
#
# What their simulator did (scripts/simulation.py in thecountoftuscany/crazyflie-run-and-tumble),
# measured on their 20 saved rollouts, and how this tree does the same at 1 px = 1 cm:
# - Time is booked, not simulated: 10 ms per run step, 0.1 s per avoidance, and for a tumble a
#   uniform 0-1.5 s during which the robot turns on the spot (at 187 deg/s, fitted on 161 tumbles;
#   3.26 rad/s from their 0.005 rad per drawn frame). Here the world's clock runs and each
#   manoeuvre takes that long: a tumble turns a uniform 0-280 deg at 187 deg/s, so it lasts
#   U(0, 1.5) s. Their booking leaves out the 10 ms forward step that ends a tumble and the 20 ms
#   turn-and-forward that ends an avoidance; this clock counts them (about 0.3 s a rollout).
# - A run step moves 2.1 px (median over 5585 steps: 7 frames of 0.3 px): 2.1 m/s for 10 ms.
#   An avoidance strafes about 18.6 px in 0.1 s (1.86 m/s), away from the nearest of the four
#   beams, then turns 1.9 deg and steps forward (behind: only the step).
# - The light reads 1e5 / d_px^2, noiseless, every step (here K = 10 lux m^2, h = 0); the source
#   is declared when a raw reading reaches 1e4 (3.2 cm). The beams are single noiseless rays
#   with the whole arena in range; the robot has no inertia and, here, a 5 mm radius.
# - The arena: 700 x 700 px, the light in the centre, the start (100, 600) px heading 5 rad, and
#   the five discs of their seed 0, the layout of all 20 rollouts (scenarios/authors-sim.yaml).
version: 1
name: authors-sim
description: The authors' simulator in its own terms (booked durations, their tumble timing and step), 1 px = 1 cm.

sensor:
  type: light
  k: 10.0               # 1e5 / d_px^2 = 10 / d_m^2
  h: 0.0
  ambient: 0.0
  rel_noise: 0.0
  flicker: 0.0
  waver: 0.0
  rate_hz: 200          # a fresh reading at every step
  quantise: false
world:
  type: sim
  physics_hz: 200
  velocity_tau: 0.0     # no inertia
  yaw_tau: 0.0
  drone_radius: 0.005   # their robot is a point
  range_max: 10.0       # full range over the arena
  beam_fov: 0.0
  beam_rays: 1
  range_hz: 200
  range_noise: 0.0
  sensor_noise: 0.0
  battery: 0            # a simulation without a battery

scenario:
  arena: [7.0, 7.0]
  source: [3.5, 3.5]
  start: [1.0, 6.0]
  start_yaw: 286.479    # 5 rad
  success_radius: 0.05  # their declaration fires within 3.2 cm
  obstacles:            # their seed-0 discs, (x, y, r) px / 100
    - disc: [4.74, 0.85, 0.44]
    - disc: [5.59, 5.33, 0.36]
    - disc: [3.55, 5.33, 0.45]
    - disc: [6.39, 2.65, 0.42]
    - disc: [1.94, 3.40, 0.52]

run:
  tick_hz: 200          # two ticks a step: a manoeuvre succeeds on its last tick and the next
                        # decision comes one tick later, so each phase below is 5 ms short
  max_time: 300

parameters:
  stop_threshold: 10000.0   # raw reading, their max_intensity_thresh
  obst_threshold: 0.4       # their dist_thresh, 40 px
  fwd_velocity: 2.1         # m/s: 2.1 px per 10 ms step
  run_time: 0.005           # + the tick before the next decision: a 10 ms step
  turn_rate: 187.0          # deg/s
  max_angle: 280.0          # = 1.5 s x 187 deg/s: the tumble lasts U(0, 1.5) s
  tumble_time: 0.005        # the 10 ms step forward after the turn
  strafe_velocity: 1.86
  strafe_time: 0.1          # their ao_time
  ao_angle: 1.87            # 10 ms of turning
  ao_time: 0.005            # then one 10 ms step forward
  window: 1                 # raw readings compared

tree:
  Sequence:
    name: mission
    memory: true
    children:
      - TakeOff: {height: 0.05, climb_velocity: 2.0}   # 25 ms: their robot never left the ground
      - Repeat:
          name: keep seeking
          num_success: -1
          child:
            Selector:
              name: seek loop
              children:
                - Sequence: {name: 'at source?', children: [ReadingAbove, SourceDeclared]}
                - Sequence: {name: avoid, memory: true, children: [AnyBeamWithin, PaperAvoid]}
                - Selector:
                    name: run or tumble
                    memory: true
                    children:
                      - Sequence: {name: improving, memory: true, children: [SignalImproved, Run]}
                      - PaperTumble
