<?xml version="1.0" encoding="UTF-8"?>
<!-- bt-seek tree file (BehaviorTree.CPP v4). <BtSeekConfig> holds the run configuration;
     BehaviorTree.CPP ignores it. The Script in <Sequence name="BtSeekParameters"> puts the
     parameters on the blackboard, where BT.CPP's {key} ports read them. See docs/xml.md. -->
<root BTCPP_format="4" main_tree_to_execute="paper-sim">
  <BtSeekConfig name="paper-sim" description="The authors' simulator, in metres (1 px = 1 cm), with Table I's simulation parameters." version="1">
    <sensor type="light" k="10.0" h="0.0" ambient="0.0" rel_noise="0.0" rate_hz="100" quantise="false" />
    <world type="sim" physics_hz="100" velocity_tau="0.0" yaw_tau="0.0" range_max="10.0" beam_fov="0.0" range_hz="100" range_noise="0.0" sensor_noise="0.0" />
    <scenario arena="[7.0, 7.0]" source="[3.5, 3.5]" start_distance="[3.5355, 3.5355]" success_radius="0.15" random_obstacles="{count: 5, size: [0.2, 0.6], placement: uniform, clearance: 0.3, gap: 0.1}" />
    <run tick_hz="100" max_time="300" />
  </BtSeekConfig>
  <BehaviorTree ID="paper-sim">
    <Sequence name="BtSeekParameters">
      <Script code="stop_threshold:=10000.0; fwd_velocity:=0.9; run_time:=0.01; ao_time:=0.1; ao_angle:=0.1; obst_threshold:=0.4; turn_rate:=720.0; turn_gain:=100.0; window:=1" />
      <Sequence name="mission">
        <TakeOff height="0.3" climb_velocity="2.0" />
        <Repeat name="keep seeking" num_cycles="-1">
          <ReactiveFallback name="seek loop">
            <ReactiveSequence name="at source?">
              <SignalAbove stop_threshold="{stop_threshold}" />
              <SourceDeclared />
            </ReactiveSequence>
            <Sequence name="avoid">
              <ObstacleNear obst_threshold="{obst_threshold}" />
              <AvoidObstacle fwd_velocity="{fwd_velocity}" turn_rate="{turn_rate}" turn_gain="{turn_gain}" obst_threshold="{obst_threshold}" ao_time="{ao_time}" ao_angle="{ao_angle}" />
            </Sequence>
            <Fallback name="run or tumble">
              <Sequence name="improving">
                <SignalImproved />
                <Run fwd_velocity="{fwd_velocity}" run_time="{run_time}" />
              </Sequence>
              <Tumble fwd_velocity="{fwd_velocity}" turn_rate="{turn_rate}" turn_gain="{turn_gain}" />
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
    <Condition ID="ObstacleNear">
      <input_port name="obst_threshold" type="double" default="0.5">an obstacle closer than this on any horizontal beam triggers avoidance [m]</input_port>
    </Condition>
    <Action ID="Run">
      <input_port name="fwd_velocity" type="double" default="0.1">forward speed of a run (the strafe speed when avoiding) [m/s]</input_port>
      <input_port name="run_time" type="double" default="1.0">how long one run lasts [s]</input_port>
    </Action>
    <Condition ID="SignalAbove">
      <input_port name="stop_threshold" type="double">the filtered signal at which the source is declared [signal units]</input_port>
    </Condition>
    <Condition ID="SignalImproved">
      <input_port name="margin" type="double" default="0.0">how much the signal must beat the previous value by [signal units]</input_port>
    </Condition>
    <Action ID="SourceDeclared">
      <input_port name="land_velocity" type="double" default="0.2">descent speed [m/s]</input_port>
    </Action>
    <Action ID="TakeOff">
      <input_port name="height" type="double" default="0.3">flight height (the paper flew at 0.3 m) [m]</input_port>
      <input_port name="climb_velocity" type="double" default="0.3">climb speed [m/s]</input_port>
    </Action>
    <Action ID="Tumble">
      <input_port name="fwd_velocity" type="double" default="0.1">forward speed of a run (the strafe speed when avoiding) [m/s]</input_port>
      <input_port name="turn_rate" type="double" default="90.0">yaw rate of turns [deg/s]</input_port>
      <input_port name="turn_gain" type="double" default="4.0">yaw rate per radian still to turn, below turn_rate [1/s]</input_port>
      <input_port name="max_angle" type="double" default="180.0">largest tumble angle [deg]</input_port>
    </Action>
  </TreeNodesModel>
</root>
