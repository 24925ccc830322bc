"""The trees the node-by-node tests drive every engine's forms on (tests/test_batch.py, tests/test_c_engine.py): the
shipped trees, zoos of every node kind, random trees of every compiled node kind (hypothesis), and the reference
driver's trace as tuples."""

from __future__ import annotations

from hypothesis import strategies as st

from bt_seek import load_tree_file
from bt_seek.run.behaviour_check import Inputs, drive_reference
from conftest import ROOT

TREES = ROOT / "trees"


def reference_trace(tf, inputs: Inputs, seed: int, ticks: int):
    r = drive_reference(tf, inputs, seed, ticks)
    return r.statuses, r.commands, r.flight, r.declared


NODE_ZOO = """
version: 1
sensor: heat
world: sim
parameters: {fwd_velocity: 0.3, obst_threshold: 0.35, stop_threshold: 21.0, stop_rise: 1.5, run_time: 0.3,
             settle_time: 0.4, ao_time: 0.3, ao_angle: 30.0}
tree:
  Sequence:
    memory: true
    children:
      - TakeOff: {height: 0.3}
      - Repeat:
          num_success: 25
          child:
            Selector:
              memory: false
              children:
                - Sequence: {children: [SignalAbove, Inverter: {child: ObstacleNear}, Land]}
                - Timeout:
                    duration: 0.5
                    child: {Sequence: {memory: true, children: [ObstacleNear, AvoidObstacle]}}
                - Retry:
                    num_failures: 2
                    child:
                      Selector:
                        memory: true
                        children:
                          - Sequence: {memory: true, children: [SignalImproved, Run, Settle]}
                          - Sequence: {memory: false, children: [RunningIsSuccess: {child: Tumble}, SignalRisen,
                                                                  FailureIsRunning: {child: AlwaysFailure}]}
                - AlwaysSuccess
"""


PAPER_ZOO = """
version: 1
sensor: light
world: sim
parameters: {fwd_velocity: 0.3, obst_threshold: 0.5, stop_threshold: 21.5, strafe_time: 0.4, ao_time: 0.3,
             tumble_time: 0.3, turn_rate: 300.0}
tree:
  Sequence:
    memory: true
    children:
      - TakeOff
      - Repeat:
          child:
            Selector:
              memory: true
              children:
                - Sequence: {children: [ReadingAbove, SourceDeclared]}
                - Sequence: {children: [AnyBeamWithin, PaperAvoid]}
                - Sequence: {children: [RawAboveMean, Run: {run_time: 0.2}]}
                - PaperTumble
"""


STRATEGY_ZOO = """
version: 1
sensor: heat
world: sim
parameters: {fwd_velocity: 0.3, run_time: 0.3, settle_time: 0.2, lost_drop: 3.0, arrive_radius: 0.05,
             turn_rate: 180.0, grid_half: 1.5, grid_cells: 7, min_samples: 5, fit_model: FIT_MODEL,
             fit_length: 0.5, fit_slope: FIT_SLOPE}
tree:
  Sequence:
    memory: true
    children:
      - TakeOff: {height: 0.3}
      - Repeat:
          num_success: 60
          child:
            Sequence:
              memory: false
              children:
                - FitSource
                - Selector:
                    memory: false
                    children:
                      - Sequence: {memory: true, children: [SignalLost, ReturnToBest, Settle]}
                      - Sequence: {memory: true, children: [FaceEstimate, Run]}
                      - Selector:
                          memory: true
                          children:
                            - Sequence: {memory: true, children: [SignalImproved, Run]}
                            - Sequence: {memory: true, children: [FaceProbeBest, Run]}  # without samples: fails
                            - Sequence:
                                memory: true
                                children:
                                  - Repeat:
                                      num_success: 3
                                      child: {Sequence: {memory: true, children: [TurnBy: {turn_angle: -120.0}, Run,
                                                                                   ProbeMark]}}
                                  - FaceProbeBest
                                  - Run
"""


_FIT = STRATEGY_ZOO.replace("FIT_MODEL", "log").replace("FIT_SLOPE", "0.0")


STRATEGY_ZOOS = {  # the probe reached where no estimate pre-empts it; the fit in both shapes, fitted and given slope
    "probe zoo": _FIT.replace("                      - Sequence: {memory: true, children: [FaceEstimate, Run]}\n", ""),
    "fit zoo": _FIT,
    "fit zoo, exp, slope": STRATEGY_ZOO.replace("FIT_MODEL", "exp").replace("FIT_SLOPE", "2.0"),
    "fit zoo, inverse": STRATEGY_ZOO.replace("FIT_MODEL", "inverse").replace("FIT_SLOPE", "0.0")}


def tree_of(tmp_path, text=None, name="heat.yaml"):
    if text is None:
        return load_tree_file(TREES / name)
    path = tmp_path / "zoo.yaml"
    path.write_text(text)
    return load_tree_file(path)


ITE_TREE = """version: 1
sensor: heat
world: sim
parameters: {fwd_velocity: 0.3, obst_threshold: 0.35, stop_threshold: 21.0, run_time: 0.3, settle_time: 0.4,
             ao_time: 0.3, ao_angle: 30.0}
tree:
  Repeat:
    child:
      IfThenElse:
        children:
          - ObstacleNear
          - AvoidObstacle
          - IfThenElse:
              children:
                - SignalImproved
                - Sequence: {memory: true, children: [Run, Settle]}
                - Selector:
                    children:
                      - IfThenElse: {children: [SignalAbove, SourceDeclared]}
                      - Sequence: {memory: true, children: [Tumble, Run]}
"""


_CONDITIONS = ["ObstacleNear: {obst_threshold: 0.5}", "SignalAbove: {stop_threshold: 21.0}",
               "SignalRisen: {stop_rise: 1.5}", "SignalImproved", "AnyBeamWithin: {obst_threshold: 0.5}", "RawAboveMean",
               "ReadingAbove: {stop_threshold: 21.0}", "AlwaysSuccess", "AlwaysFailure"]


_ACTIONS = ["Run: {run_time: 0.2}", "Settle: {settle_time: 0.3}", "Tumble: {turn_rate: 200.0}",
            "AvoidObstacle: {ao_time: 0.2, obst_threshold: 0.5}", "PaperTumble: {tumble_time: 0.2, turn_rate: 300.0}",
            "PaperAvoid: {strafe_time: 0.2, ao_time: 0.1}", "TakeOff", "Land", "SourceDeclared"]


_MAPS = ["Inverter", "SuccessIsFailure", "FailureIsSuccess", "SuccessIsRunning", "FailureIsRunning",
         "RunningIsFailure", "RunningIsSuccess", "PassThrough"]


def random_trees():
    """Random trees of every compiled node kind, as YAML flow text."""
    leaf = st.sampled_from(_CONDITIONS + _ACTIONS)

    def extend(children):
        composite = st.builds(lambda kind, memory, kids: f"{kind}: {{memory: {memory}, children: [{', '.join(kids)}]}}",
                              st.sampled_from(["Sequence", "Selector"]), st.sampled_from(["true", "false"]),
                              st.lists(children, min_size=1, max_size=4))
        decorator = st.one_of(
            st.builds(lambda d, c: f"{d}: {{child: {{{c}}}}}", st.sampled_from(_MAPS), children),
            st.builds(lambda n, c: f"Repeat: {{num_success: {n}, child: {{{c}}}}}", st.sampled_from([-1, 1, 3]),
                      children),
            st.builds(lambda n, c: f"Retry: {{num_failures: {n}, child: {{{c}}}}}", st.sampled_from([1, 2, 4]),
                      children),
            st.builds(lambda d, c: f"Timeout: {{duration: {d}, child: {{{c}}}}}", st.sampled_from([0.1, 0.35, 1.0]),
                      children))
        branches = st.builds(lambda kids: f"IfThenElse: {{children: [{', '.join(kids)}]}}",
                             st.lists(children, min_size=2, max_size=3))
        return st.one_of(composite, composite, decorator, branches)

    return st.recursive(leaf, extend, max_leaves=12)


_HEAD = """version: 1
sensor: heat
world: sim
tree: {Repeat: {child: {%s}}}
"""
