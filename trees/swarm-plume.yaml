# A swarm seeking a gas leak together (bt-seek's, not the paper's): plume-cast-tuned's cast-and-surge on each of
# three drones, which share their best rise over the radio and fly to a teammate's best when it beats their own
# by team_margin (the shared best, as swarm-heat.yaml; Sniffy Bug's swarm rule). plume-cast-tuned.yaml with
# scenario.drones: 3 is the same three drones searching alone: the baseline (docs/swarms.md). team_margin was set
# once, to about a third of near_level (a strong reading), and not tuned.
#
#   bt-seek run trees/swarm-plume.yaml
#   bt-seek run trees/swarm-plume.yaml --set scenario.radio.loss=0.3
#
version: 1
name: swarm-plume
description: Three drones cast and surge up a gas plume, each flying to a teammate's shared best rise when it beats its own.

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
  team_margin: 1.0        # ppm a teammate's best rise must beat this drone's own by to be joined
  max_age: 3.0            # s: an older packet is not acted on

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
                - Sequence:
                    name: join the best?
                    children:
                      - ShareBest         # this drone's best rise and where; shared over the radio
                      - TeamBetter        # a teammate's fresh shared best is above ours by team_margin, and away
                      - JoinTeamBest      # fly there at fwd_velocity
                - CastAndSurge
