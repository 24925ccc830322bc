# swarm-plume.yaml with its fourteen parameters tuned for three drones (bt-seek's, not the paper's): bt-seek tune,
# 60 trials (TPE, seed 0) on seeds 0-199 of this tree's plume, objective success=1,spl=1 (a swarm's SPL is its
# finder's), on the batch engine. The best trial (50) scored 187/200 there, the tree as written 166/200; its
# values are rounded to four figures here. plume-cast-tuned-3.yaml is the baseline tuned the same way (the same
# space but the two team parameters, the same seeds, trials and objective): three drones searching alone. The
# held-out figures, seeds 20000 up, are in docs/results.md's swarm table. The tuning command:
#   bt-seek tune trees/swarm-plume.yaml --objective success=1,spl=1 --trials 60 --episodes 200 \
#     --space rise_level=0.05..0.5 --space surge_time=1..8 --space approach_level=0.5..6 \
#     --space approach_speed=0.03..0.3 --space near_level=1..6 --space near_hits=8..30:int \
#     --space near_peak=0.5..1.0 --space cast_leg=0.2..2 --space cast_growth=0..1.5 --space cast_drift=-0.1..0.3 \
#     --space surge_speed=0.1..0.5 --space cast_speed=0.1..0.5 --space team_margin=0.2..4 --space max_age=0.5..6
#
#   bt-seek run trees/swarm-plume-tuned.yaml
#
version: 1
name: swarm-plume-tuned
description: swarm-plume with its parameters tuned for three drones on seeds 0-199 (bt-seek tune, 60 trials, success and SPL).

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
  rise_level: 0.1482         # ppm above the moving average: a hit (a burst's onset)
  surge_speed: 0.1879        # m/s
  surge_time: 5.433         # s of surge after the last hit
  cast_speed: 0.2344         # m/s
  cast_leg: 1.554           # m, the first cast leg
  cast_growth: 1.16         # each leg this much longer than the last
  on_blocked: turn        # a cast leg an avoidance cut short goes back the other way
  approach_level: 4.646
  approach_speed: 0.1658
  cast_drift: 0.01855
  near_level: 4.204         # ppm above the lowest: a strong reading
  near_window: 30         # readings (3 s at 10 Hz)
  near_hits: 24           # strong readings among them that declare the leak
  near_peak: 0.6295          # ... the latest at least this share of the window's highest
  obst_threshold: 0.35    # m
  fwd_velocity: 0.3       # m/s, the avoidance's strafe
  ao_time: 0.5            # s
  window: 30              # samples in the moving average (3 s)
  team_margin: 2.08       # ppm a teammate's best rise must beat this drone's own by to be joined
  max_age: 4.821          # s: an older packet is not acted on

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
