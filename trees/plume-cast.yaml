# Gas-plume seeking by cast-and-surge (Kennedy 1983): surge upwind on a hit, cast crosswind in
# growing legs when the plume is lost; declare the leak when most recent readings are strong.
#
#   bt-seek run trees/plume-cast.yaml                      # plume-open's room, seed 0
#   bt-seek run trees/plume-cast.yaml --scenario plume-clutter
#
# The wind's direction is known (wind_dir, shared with the gas sensor): a Crazyflie has no wind
# sensor. The motion strafes in the world's frame. docs/plumes.md and docs/strategies.md.
version: 1
name: plume-cast
description: Cast-and-surge in an intermittent gas plume, the leak declared on a share of strong readings.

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
  rise_level: 0.2         # ppm above the moving average: a hit (a burst's onset)
  surge_speed: 0.3        # m/s
  surge_time: 2.0         # s of surge after the last hit
  cast_speed: 0.3         # m/s
  cast_leg: 0.6           # m, the first cast leg
  cast_growth: 0.5        # each leg this much longer than the last
  on_blocked: turn        # a cast leg an avoidance cut short goes back the other way
  near_level: 2.0         # ppm above the lowest: a strong reading
  near_window: 30         # readings (3 s at 10 Hz)
  near_hits: 24           # strong readings among them that declare the leak
  near_peak: 0.9          # ... the latest at least this share of the window's highest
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
