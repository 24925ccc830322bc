<?xml version="1.0" encoding="UTF-8"?>
<!-- bt-seek tree file (BehaviorTree.CPP v4). <BtSeekConfig> holds the run configuration;
     BehaviorTree.CPP ignores it. The Script in <Sequence name="BtSeekParameters"> puts the
     parameters on the blackboard, where BT.CPP's {key} ports read them. See docs/xml.md. -->
<root BTCPP_format="4" main_tree_to_execute="paper-heat">
  <BtSeekConfig name="paper-heat" description="The authors' heat-seeking flight script as a tree (raw reading vs window mean, blocking manoeuvres)." version="1">
    <sensor type="heat" />
    <world type="sim" />
    <scenario arena="[3.6, 2.2]" source="[2.9, 1.1]" start_distance="[1.2, 1.8]" success_radius="0.5" random_obstacles="{count: 2, size: [0.1, 0.2], placement: path, clearance: 0.5, gap: 0.7, wall_gap: 0.3, passage: 0.4}" />
    <run tick_hz="100" max_time="420" />
  </BtSeekConfig>
  <BehaviorTree ID="paper-heat">
    <Sequence name="BtSeekParameters">
      <Script code="stop_threshold:=30.0; window:=30; fwd_velocity:=0.2; run_time:=1.0; settle_time:=3.0; obst_threshold:=0.35; strafe_velocity:=0.1; strafe_time:=1.0; ao_angle:=20.0; ao_time:=0.5; tumble_time:=0.5; max_angle:=180.0; turn_rate:=72.0" />
      <Sequence name="mission">
        <TakeOff height="0.3" climb_velocity="0.2" />
        <Repeat name="control loop" num_cycles="-1">
          <Fallback name="one decision">
            <Sequence name="at the maximum?">
              <ReadingAbove stop_threshold="{stop_threshold}" />
              <SourceDeclared />
            </Sequence>
            <Sequence name="obstacle?">
              <AnyBeamWithin obst_threshold="{obst_threshold}" />
              <PaperAvoid fwd_velocity="{fwd_velocity}" turn_rate="{turn_rate}" obst_threshold="{obst_threshold}" strafe_velocity="{strafe_velocity}" strafe_time="{strafe_time}" ao_angle="{ao_angle}" ao_time="{ao_time}" />
            </Sequence>
            <Sequence name="rising?">
              <RawAboveMean />
              <Run fwd_velocity="{fwd_velocity}" run_time="{run_time}" />
              <Settle settle_time="{settle_time}" />
            </Sequence>
            <PaperTumble fwd_velocity="{fwd_velocity}" turn_rate="{turn_rate}" max_angle="{max_angle}" tumble_time="{tumble_time}" />
          </Fallback>
        </Repeat>
      </Sequence>
    </Sequence>
  </BehaviorTree>
  <TreeNodesModel>
    <Condition ID="AnyBeamWithin">
      <input_port name="obst_threshold" type="double" default="0.5">an obstacle closer than this on any horizontal beam triggers avoidance [m]</input_port>
    </Condition>
    <Action ID="PaperAvoid">
      <input_port name="fwd_velocity" type="double" default="0.1">forward speed of a run (the strafe speed when avoiding) [m/s]</input_port>
      <input_port name="turn_rate" type="double" default="72.0">yaw rate of the open-loop turns (cflib MotionCommander's default: 72) [deg/s]</input_port>
      <input_port name="obst_threshold" type="double" default="0.5">an obstacle closer than this on any horizontal beam triggers avoidance [m]</input_port>
      <input_port name="strafe_velocity" type="double" default="0.1">strafe speed [m/s]</input_port>
      <input_port name="strafe_time" type="double" default="1.0">how long to strafe [s]</input_port>
      <input_port name="ao_angle" type="double" default="20.0">turn after strafing [deg]</input_port>
      <input_port name="ao_time" type="double" default="0.5">how long to go forward at the end [s]</input_port>
    </Action>
    <Action ID="PaperTumble">
      <input_port name="fwd_velocity" type="double" default="0.1">forward speed of a run (the strafe speed when avoiding) [m/s]</input_port>
      <input_port name="turn_rate" type="double" default="72.0">yaw rate of the open-loop turns (cflib MotionCommander's default: 72) [deg/s]</input_port>
      <input_port name="max_angle" type="double" default="180.0">largest tumble angle [deg]</input_port>
      <input_port name="tumble_time" type="double" default="0.5">how long to go forward after the turn [s]</input_port>
    </Action>
    <Condition ID="RawAboveMean" />
    <Condition ID="ReadingAbove">
      <input_port name="stop_threshold" type="double">the reading at which the source is declared [signal units]</input_port>
    </Condition>
    <Action ID="Run">
      <input_port name="fwd_velocity" type="double" default="0.1">forward speed of a run (the strafe speed when avoiding) [m/s]</input_port>
      <input_port name="run_time" type="double" default="1.0">how long one run lasts [s]</input_port>
    </Action>
    <Action ID="Settle">
      <input_port name="settle_time" type="double" default="3.0">how long to hover after a run [s]</input_port>
    </Action>
    <Action ID="SourceDeclared">
      <input_port name="land_velocity" type="double" default="0.2">descent speed [m/s]</input_port>
    </Action>
    <Action ID="TakeOff">
      <input_port name="height" type="double" default="0.3">flight height (the paper flew at 0.3 m) [m]</input_port>
      <input_port name="climb_velocity" type="double" default="0.3">climb speed [m/s]</input_port>
    </Action>
  </TreeNodesModel>
</root>
