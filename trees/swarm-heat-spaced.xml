<?xml version="1.0" encoding="UTF-8"?>
<!-- bt-seek tree file (BehaviorTree.CPP v4). <BtSeekConfig> holds the run configuration;
     BehaviorTree.CPP ignores it. The Script in <Sequence name="BtSeekParameters"> puts the
     parameters on the blackboard, where BT.CPP's {key} ports read them. See docs/xml.md. -->
<root BTCPP_format="4" main_tree_to_execute="swarm-heat-spaced">
  <BtSeekConfig name="swarm-heat-spaced" description="Three drones seek a fire by heat.yaml's run-and-tumble and the shared best, each moving away from a teammate closer than spacing." version="1">
    <sensor type="heat" />
    <world type="sim" />
    <scenario drones="3" drone_spacing="0.5" radio="{loss: 0.0, range_m: 20.0, latency_s: 0.005, budget_hz: 20.0}" arena="[3.6, 2.2]" source="[2.9, 1.1]" start_distance="[1.2, 1.8]" success_radius="0.5" random_obstacles="{count: 2, size: [0.1, 0.2], placement: path, clearance: 0.5, gap: 0.7, wall_gap: 0.3, passage: 0.4}" />
    <run tick_hz="10" max_time="420" />
  </BtSeekConfig>
  <BehaviorTree ID="swarm-heat-spaced">
    <Sequence name="BtSeekParameters">
      <Script code="stop_rise:=5.0; fwd_velocity:=0.3; run_time:=1.0; settle_time:=3.0; ao_time:=0.5; ao_angle:=20.0; obst_threshold:=0.35; window:=30; team_margin:=0.5; max_age:=3.0; spacing:=0.5" />
      <Sequence name="mission">
        <TakeOff height="0.3" />
        <Repeat name="keep seeking" num_cycles="-1">
          <ReactiveFallback name="seek loop">
            <ReactiveSequence name="at source?">
              <SignalRisen stop_rise="{stop_rise}" />
              <SourceDeclared />
            </ReactiveSequence>
            <Sequence name="avoid">
              <ObstacleNear obst_threshold="{obst_threshold}" />
              <AvoidObstacle fwd_velocity="{fwd_velocity}" obst_threshold="{obst_threshold}" ao_time="{ao_time}" ao_angle="{ao_angle}" />
            </Sequence>
            <ReactiveSequence name="keep apart?">
              <SharePlace />
              <TeamTooClose spacing="{spacing}" max_age="{max_age}" />
              <MoveApart fwd_velocity="{fwd_velocity}" />
            </ReactiveSequence>
            <ReactiveSequence name="join the best?">
              <ShareBest />
              <TeamBetter team_margin="{team_margin}" max_age="{max_age}" />
              <JoinTeamBest fwd_velocity="{fwd_velocity}" />
            </ReactiveSequence>
            <Fallback name="run or tumble">
              <Sequence name="improving">
                <SignalImproved />
                <Run fwd_velocity="{fwd_velocity}" run_time="{run_time}" />
                <Settle settle_time="{settle_time}" />
              </Sequence>
              <Sequence name="tumbling">
                <Tumble fwd_velocity="{fwd_velocity}" />
                <Run name="run after tumble" fwd_velocity="{fwd_velocity}" run_time="{run_time}" />
                <Settle name="settle after tumble" settle_time="{settle_time}" />
              </Sequence>
            </Fallback>
          </ReactiveFallback>
        </Repeat>
      </Sequence>
    </Sequence>
  </BehaviorTree>
  <TreeNodesModel>
    <Action ID="AvoidObstacle">
      <input_port name="fwd_velocity" type="double" default="0.1">forward speed of a run (the strafe speed when avoiding) [m/s]</input_port>
      <input_port name="turn_rate" type="double" default="90.0">yaw rate of turns [deg/s]</input_port>
      <input_port name="turn_gain" type="double" default="4.0">yaw rate per radian still to turn, below turn_rate [1/s]</input_port>
      <input_port name="obst_threshold" type="double" default="0.5">an obstacle closer than this on any horizontal beam triggers avoidance [m]</input_port>
      <input_port name="ao_time" type="double" default="2.0">how long to strafe away [s]</input_port>
      <input_port name="ao_angle" type="double" default="20.0">how far to turn away after strafing [deg]</input_port>
    </Action>
    <Action ID="JoinTeamBest">
      <input_port name="fwd_velocity" type="double" default="0.1">forward speed of a run (the strafe speed when avoiding) [m/s]</input_port>
      <input_port name="arrive_radius" type="double" default="0.1">a return to a remembered point ends this close to it [m]</input_port>
    </Action>
    <Action ID="MoveApart">
      <input_port name="fwd_velocity" type="double" default="0.1">forward speed of a run (the strafe speed when avoiding) [m/s]</input_port>
      <input_port name="arrive_radius" type="double" default="0.1">a return to a remembered point ends this close to it [m]</input_port>
    </Action>
    <Condition ID="ObstacleNear">
      <input_port name="obst_threshold" type="double" default="0.5">an obstacle closer than this on any horizontal beam triggers avoidance [m]</input_port>
    </Condition>
    <Action ID="Run">
      <input_port name="fwd_velocity" type="double" default="0.1">forward speed of a run (the strafe speed when avoiding) [m/s]</input_port>
      <input_port name="run_time" type="double" default="1.0">how long one run lasts [s]</input_port>
    </Action>
    <Action ID="Settle">
      <input_port name="settle_time" type="double" default="3.0">how long to hover after a run [s]</input_port>
    </Action>
    <Condition ID="ShareBest" />
    <Condition ID="SharePlace" />
    <Condition ID="SignalImproved">
      <input_port name="margin" type="double" default="0.0">how much the signal must beat the previous value by [signal units]</input_port>
    </Condition>
    <Condition ID="SignalRisen">
      <input_port name="stop_rise" type="double">how far the filtered signal must rise above the baseline to declare the source [signal units]</input_port>
      <input_port name="baseline" type="std::string" default="minimum">what the rise is measured from: the lowest filtered value so far, or the first</input_port>
    </Condition>
    <Action ID="SourceDeclared">
      <input_port name="land_velocity" type="double" default="0.2">descent speed [m/s]</input_port>
    </Action>
    <Action ID="TakeOff">
      <input_port name="height" type="double" default="0.3">flight height (the paper flew at 0.3 m) [m]</input_port>
      <input_port name="climb_velocity" type="double" default="0.3">climb speed [m/s]</input_port>
    </Action>
    <Condition ID="TeamBetter">
      <input_port name="team_margin" type="double" default="0.5">how far another drone's best rise must be above this drone's own to be joined [signal units]</input_port>
      <input_port name="max_age" type="double" default="3.0">a teammate's packet older than this is not acted on [s]</input_port>
      <input_port name="min_distance" type="double" default="0.4">a teammate's best closer than this to the drone is not flown to (it is here) [m]</input_port>
    </Condition>
    <Condition ID="TeamTooClose">
      <input_port name="spacing" type="double" default="0.5">a teammate closer than this is moved away from, this far [m]</input_port>
      <input_port name="max_age" type="double" default="3.0">a teammate's packet older than this is not acted on [s]</input_port>
    </Condition>
    <Action ID="Tumble">
      <input_port name="fwd_velocity" type="double" default="0.1">forward speed of a run (the strafe speed when avoiding) [m/s]</input_port>
      <input_port name="turn_rate" type="double" default="90.0">yaw rate of turns [deg/s]</input_port>
      <input_port name="turn_gain" type="double" default="4.0">yaw rate per radian still to turn, below turn_rate [1/s]</input_port>
      <input_port name="max_angle" type="double" default="180.0">largest tumble angle [deg]</input_port>
    </Action>
  </TreeNodesModel>
</root>
