# plume-cast-tuned.yaml tuned again, for three drones searching alone (bt-seek's, not the paper's): the baseline
# swarm-plume-tuned.yaml is measured against, tuned the same way. bt-seek tune, 60 trials (TPE, seed 0) on seeds
# 0-199 with scenario.drones=3, objective success=1,spl=1 (a swarm's SPL is its finder's), on the batch engine,
# over swarm-plume-tuned's space less its two team parameters. The best trial (21) scored 191/200 there, the tree
# as written (plume-cast-tuned's values) 173/200; its values are rounded to four figures here. The drones share
# nothing: each searches alone. The held-out figures, seeds 20000 up, are in docs/results.md's swarm table.
# The tuning command:
#   bt-seek tune trees/plume-cast-tuned.yaml --set scenario.drones=3 --objective success=1,spl=1 --trials 60 \
#     --episodes 200 --space rise_level=0.05..0.5 --space surge_time=1..8 --space approach_level=0.5..6 \
#     --space approach_speed=0.03..0.3 --space near_level=1..6 --space near_hits=8..30:int \
#     --space near_peak=0.5..1.0 --space cast_leg=0.2..2 --space cast_growth=0..1.5 --space cast_drift=-0.1..0.3 \
#     --space surge_speed=0.1..0.5 --space cast_speed=0.1..0.5
#
#   bt-seek run trees/plume-cast-tuned-3.yaml
#
version: 1
name: plume-cast-tuned-3
description: plume-cast tuned for three drones searching alone on seeds 0-199 (bt-seek tune, 60 trials, success and SPL), the swarm baseline.

sensor:
  type: gas               # a MOX sensor in a filament plume (bt-seek list --params)
  wind_dir: "{wind_dir}"
world: sim

scenario:                 # as scenarios/plume-open.yaml, with three drones
  drones: 3
  drone_spacing: 0.5
  arena: [10.0, 6.0]
  source: [1.5, 3.0]
  start_distance: [2.0, 5.0]
  start_bearing: [-20.0, 20.0]
  success_radius: 0.5

run:
  tick_hz: 10
  max_time: 420           # the sim world's battery (6 min airborne) lands it first

parameters:
  wind_dir: 0.0           # deg: where the wind blows toward (the sensor's and the behaviour's)
  rise_level: 0.06976        # ppm above the moving average: a hit (a burst's onset)
  surge_speed: 0.2094        # m/s
  surge_time: 6.584         # s of surge after the last hit
  cast_speed: 0.2724         # m/s
  cast_leg: 1.385           # m, the first cast leg
  cast_growth: 0.9743       # each leg this much longer than the last
  on_blocked: turn        # a cast leg an avoidance cut short goes back the other way
  approach_level: 3.427
  approach_speed: 0.2237
  cast_drift: 0.07985
  near_level: 3.685         # ppm above the lowest: a strong reading
  near_window: 30         # readings (3 s at 10 Hz)
  near_hits: 22           # strong readings among them that declare the leak
  near_peak: 0.6306          # ... the latest at least this share of the window's highest
  obst_threshold: 0.35    # m
  fwd_velocity: 0.3       # m/s, the avoidance's strafe
  ao_time: 0.5            # s
  window: 30              # samples in the moving average (3 s)

tree:
  Sequence:
    name: mission
    memory: true
    children:
      - TakeOff: {height: 0.3}
      - Repeat:
          name: keep seeking
          num_success: -1
          child:
            Selector:
              name: seek loop
              memory: false           # reactive: declaration, then avoidance, pre-empt the search
              children:
                - Sequence:
                    name: at source?
                    children:
                      - PlumeSourceNear
                      - SourceDeclared
                - Sequence:
                    name: avoid
                    memory: true
                    children:
                      - ObstacleNear
                      - AvoidObstacle
                - CastAndSurge
