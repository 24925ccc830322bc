# plume-infotaxis with a second declaration rule: the leak is declared when the posterior's mass is
# near the drone AND most of the last 3 s of readings are strong, the latest near their peak
# (PlumeSourceNear, with plume-cast-tuned's values). A bt-seek variant, not a published method:
# infotaxis alone declares early, 0.5-1.5 m off the leak; the readings' rule confirms it.
#
#   bt-seek run trees/plume-infotaxis-confirm.yaml
#
# Its held-out figures are in docs/results.md's plume table.
version: 1
name: plume-infotaxis-confirm
description: Infotaxis in a gas plume, the leak declared when the posterior's mass is near and the readings strong.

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
  hit_level: 0.3          # ppm above the flight's lowest filtered reading: a hit
  step_m: 0.5             # m, one leg (one observation)
  speed: 0.3              # m/s
  strong_level: 1.5       # ppm above the lowest: a strong hit
  strong_length: 0.8      # m: strong hits fall off this fast downwind
  declare_radius: 0.3     # m: near_mass is the posterior's mass this close
  declare_mass: 0.7       # the near mass that declares the leak
  near_level: 2.654       # ppm above the lowest: a strong reading (plume-cast-tuned's rule)
  near_window: 30         # readings (3 s at 10 Hz)
  near_hits: 22           # strong readings among them
  near_peak: 0.7331       # ... the latest at least this share of the window's highest
  obst_threshold: 0.35    # m
  fwd_velocity: 0.3       # m/s, the avoidance's strafe
  ao_time: 0.5            # s
  window: 30              # samples in the moving average (the lowest filtered reading's)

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
                      - PlumeSourceNear   # ticked every tick: its window of readings
                      - SourceLikely
                      - SourceDeclared
                - Sequence:
                    name: avoid
                    memory: true
                    children:
                      - ObstacleNear
                      - AvoidObstacle
                - Infotaxis
