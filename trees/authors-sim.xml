<?xml version="1.0" encoding="UTF-8"?>
<!-- bt-seek tree file (BehaviorTree.CPP v4). <BtSeekConfig> holds the run configuration;
     BehaviorTree.CPP ignores it. The Script in <Sequence name="BtSeekParameters"> puts the
     parameters on the blackboard, where BT.CPP's {key} ports read them. See docs/xml.md. -->
<root BTCPP_format="4" main_tree_to_execute="authors-sim">
  <BtSeekConfig name="authors-sim" description="The authors' simulator in its own terms (booked durations, their tumble timing and step), 1 px = 1 cm." version="1">
    <sensor type="light" k="10.0" h="0.0" ambient="0.0" rel_noise="0.0" flicker="0.0" waver="0.0" rate_hz="200" quantise="false" />
    <world type="sim" physics_hz="200" velocity_tau="0.0" yaw_tau="0.0" drone_radius="0.005" range_max="10.0" beam_fov="0.0" beam_rays="1" range_hz="200" range_noise="0.0" sensor_noise="0.0" battery="0" />
    <scenario arena="[7.0, 7.0]" source="[3.5, 3.5]" start="[1.0, 6.0]" start_yaw="286.479" success_radius="0.05" obstacles="[{disc: [4.74, 0.85, 0.44]}, {disc: [5.59, 5.33, 0.36]}, {disc: [3.55, 5.33, 0.45]}, {disc: [6.39, 2.65, 0.42]}, {disc: [1.94, 3.4, 0.52]}]" />
    <run tick_hz="200" max_time="300" />
  </BtSeekConfig>
  <BehaviorTree ID="authors-sim">
    <Sequence name="BtSeekParameters">
      <Script code="stop_threshold:=10000.0; obst_threshold:=0.4; fwd_velocity:=2.1; run_time:=0.005; turn_rate:=187.0; max_angle:=280.0; tumble_time:=0.005; strafe_velocity:=1.86; strafe_time:=0.1; ao_angle:=1.87; ao_time:=0.005; window:=1" />
      <Sequence name="mission">
        <TakeOff height="0.05" climb_velocity="2.0" />
        <Repeat name="keep seeking" num_cycles="-1">
          <ReactiveFallback name="seek loop">
            <ReactiveSequence name="at source?">
              <ReadingAbove stop_threshold="{stop_threshold}" />
              <SourceDeclared />
            </ReactiveSequence>
            <Sequence name="avoid">
              <AnyBeamWithin obst_threshold="{obst_threshold}" />
              <PaperAvoid fwd_velocity="{fwd_velocity}" turn_rate="{turn_rate}" obst_threshold="{obst_threshold}" strafe_velocity="{strafe_velocity}" strafe_time="{strafe_time}" ao_angle="{ao_angle}" ao_time="{ao_time}" />
            </Sequence>
            <Fallback name="run or tumble">
              <Sequence name="improving">
                <SignalImproved />
                <Run fwd_velocity="{fwd_velocity}" run_time="{run_time}" />
              </Sequence>
              <PaperTumble fwd_velocity="{fwd_velocity}" turn_rate="{turn_rate}" max_angle="{max_angle}" tumble_time="{tumble_time}" />
            </Fallback>
          </ReactiveFallback>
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
    <Condition ID="ReadingAbove">
      <input_port name="stop_threshold" type="double">the reading at which the source is declared [signal units]</input_port>
    </Condition>
    <Action ID="Run">
      <input_port name="fwd_velocity" type="double" default="0.1">forward speed of a run (the strafe speed when avoiding) [m/s]</input_port>
      <input_port name="run_time" type="double" default="1.0">how long one run lasts [s]</input_port>
    </Action>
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
  </TreeNodesModel>
</root>
