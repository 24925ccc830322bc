# plume-cast.yaml with its twelve parameters tuned: bt-seek tune, 30 trials (TPE, seed 0) on seeds
# 0-79 of plume-open, objective success (trial 24 of 30: 49/80 there). Then on_blocked: turn was
# set (a cast leg an avoidance cut short goes back, instead of pinning the drone at a wall), the
# tuned values kept. Its held-out figures, on seeds 10000 up, are in docs/results.md's plume table,
# with and without it. The tuning command:
#   bt-seek tune trees/plume-cast.yaml --trials 30 --episodes 80 --space rise_level=0.05..0.5 \
#     --space surge_time=1..8 --space approach_level=0.5..6 --space approach_speed=0.03..0.3 \
#     --space near_level=1..6 --space near_hits=8..30:int --space near_peak=0.5..1.0 \
#     --space cast_leg=0.2..2 --space cast_growth=0..1.5 --space cast_drift=-0.1..0.3 \
#     --space surge_speed=0.1..0.5 --space cast_speed=0.1..0.5
#
# Cast-and-surge (Kennedy 1983): surge upwind on a hit, cast crosswind in growing legs when the
# plume is lost; declare the leak when most recent readings are strong.
#
#
# The wind's direction is known (wind_dir, shared with the gas sensor): a Crazyflie has no wind
# sensor. The motion strafes in the world's frame. docs/plumes.md and docs/strategies.md.
version: 1
name: plume-cast-tuned
description: plume-cast with its parameters tuned on seeds 0-79 (bt-seek tune, 30 trials).

sensor:
  type: gas               # a MOX sensor in a filament plume (bt-seek list --params)
  wind_dir: "{wind_dir}"
world: sim

scenario:                 # as scenarios/plume-open.yaml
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
  rise_level: 0.1199         # ppm above the moving average: a hit (a burst's onset)
  surge_speed: 0.2941        # m/s
  surge_time: 6.178         # s of surge after the last hit
  cast_speed: 0.2902         # m/s
  cast_leg: 1.621           # m, the first cast leg
  cast_growth: 1.102        # each leg this much longer than the last
  on_blocked: turn        # a cast leg an avoidance cut short goes back the other way
  approach_level: 4.237
  approach_speed: 0.2239
  cast_drift: 0.03319
  near_level: 2.654         # ppm above the lowest: a strong reading
  near_window: 30         # readings (3 s at 10 Hz)
  near_hits: 22           # strong readings among them that declare the leak
  near_peak: 0.7331          # ... the latest at least this share of the window's highest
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
