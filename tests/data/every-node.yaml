# Every control node, decorator and leaf bt-seek has, and SubTrees, in one tree: the export corpus (tests/test_xml.py).
version: 1
name: every node
description: Each composite (both memory flags, every Parallel policy), each decorator and each leaf once.
sensor: heat
world: sim
run: {tick_hz: 10, max_time: 30}
parameters:
  fwd_velocity: 0.25
  run_time: 0.000015
  obst_threshold: 0.35
  baseline: start
  stop_rise: 1.0e+20
tree:
  Sequence:
    name: mission
    memory: true
    children:
      - TakeOff
      - SubTree: {id: Leg, name: first leg, ports: {speed: 0.3, time: "{run_time}"}}
      - SubTree: {id: Leg, name: second leg, autoremap: true, ports: {speed: "{fwd_velocity}", time: 0.5}}
      - Parallel: {name: both, policy: all, memory: false, children: [AlwaysSuccess, SignalImproved]}
      - SignalRisen
      - Parallel: {name: both kept, policy: all, memory: true, children: [AlwaysSuccess, AlwaysSuccess]}
      - Parallel: {name: either, policy: one, children: [AlwaysFailure, AlwaysSuccess]}
      - Selector:
          name: pick
          memory: true
          children:
            - Inverter: {child: ObstacleNear}
            - Fallback: {memory: false, children: [AlwaysFailure, AlwaysSuccess]}
      - Repeat:
          num_success: 2
          child:
            Retry:
              num_failures: 2
              child:
                Timeout:
                  duration: 2.5
                  child:
                    OneShot:
                      on: completion
                      child:
                        Condition:
                          status: success
                          child:
                            PassThrough:
                              child:
                                RunningIsSuccess:
                                  child:
                                    RunningIsFailure:
                                      child:
                                        FailureIsSuccess:
                                          child:
                                            SuccessIsFailure:
                                              child:
                                                Inverter:
                                                  child: {Run: {name: go}}
      - FailureIsRunning: {child: {SuccessIsRunning: {child: AlwaysFailure}}}
      - SourceDeclared
# SubTrees: ports set from a value and from references, one nested SubTree reading its caller's port
subtrees:
  Leg:
    Sequence:
      name: leg
      memory: true
      children:
        - Run: {name: go, fwd_velocity: "{speed}", run_time: "{time}"}
        - SubTree: {id: Turn, ports: {pace: "{speed}"}}
  Turn:
    Tumble: {fwd_velocity: "{pace}"}
