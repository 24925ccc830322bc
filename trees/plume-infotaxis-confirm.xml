<?xml version="1.0" encoding="UTF-8"?>
<!-- bt-seek tree file (BehaviorTree.CPP v4). <BtSeekConfig> holds the run configuration;
     BehaviorTree.CPP ignores it. The Script in <Sequence name="BtSeekParameters"> puts the
     parameters on the blackboard, where BT.CPP's {key} ports read them. See docs/xml.md. -->
<root BTCPP_format="4" main_tree_to_execute="plume-infotaxis-confirm">
  <BtSeekConfig name="plume-infotaxis-confirm" description="Infotaxis in a gas plume, the leak declared when the posterior's mass is near and the readings strong." version="1">
    <sensor type="gas" wind_dir="'{wind_dir}'" />
    <world type="sim" />
    <scenario arena="[10.0, 6.0]" source="[1.5, 3.0]" start_distance="[2.0, 5.0]" start_bearing="[-20.0, 20.0]" success_radius="0.5" />
    <run tick_hz="10" max_time="420" />
  </BtSeekConfig>
  <BehaviorTree ID="plume-infotaxis-confirm">
    <Sequence name="BtSeekParameters">
      <Script code="wind_dir:=0.0; hit_level:=0.3; step_m:=0.5; speed:=0.3; strong_level:=1.5; strong_length:=0.8; declare_radius:=0.3; declare_mass:=0.7; near_level:=2.654; near_window:=30; near_hits:=22; near_peak:=0.7331; obst_threshold:=0.35; fwd_velocity:=0.3; ao_time:=0.5; window:=30" />
      <Sequence name="mission">
        <TakeOff height="0.3" />
        <Repeat name="keep seeking" num_cycles="-1">
          <ReactiveFallback name="seek loop">
            <ReactiveSequence name="at source?">
              <PlumeSourceNear near_level="{near_level}" near_window="{near_window}" near_hits="{near_hits}" near_peak="{near_peak}" />
              <SourceLikely declare_mass="{declare_mass}" />
              <SourceDeclared />
            </ReactiveSequence>
            <Sequence name="avoid">
              <ObstacleNear obst_threshold="{obst_threshold}" />
              <AvoidObstacle fwd_velocity="{fwd_velocity}" obst_threshold="{obst_threshold}" ao_time="{ao_time}" />
            </Sequence>
            <Infotaxis wind_dir="{wind_dir}" hit_level="{hit_level}" step_m="{step_m}" speed="{speed}" strong_level="{strong_level}" strong_length="{strong_length}" declare_radius="{declare_radius}" />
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
    <Action ID="Infotaxis">
      <input_port name="wind_dir" type="double" default="0.0">where the wind blows toward, counter-clockwise from +x (the gas sensor's wind_dir) [deg]</input_port>
      <input_port name="hit_level" type="double" default="0.3">a reading this far above the flight's lowest filtered reading is a hit [signal units]</input_port>
      <input_port name="grid_min_x" type="double" default="0.0">the grid's lower-left corner: where the source may be (the room) [m]</input_port>
      <input_port name="grid_min_y" type="double" default="0.0">... its y [m]</input_port>
      <input_port name="grid_max_x" type="double" default="10.0">its upper-right corner [m]</input_port>
      <input_port name="grid_max_y" type="double" default="6.0">... its y [m]</input_port>
      <input_port name="cells_x" type="int" default="20">cells along x</input_port>
      <input_port name="cells_y" type="int" default="12">cells along y (at most 400 in all)</input_port>
      <input_port name="step_m" type="double" default="0.5">one leg's length [m]</input_port>
      <input_port name="speed" type="double" default="0.3">the legs' speed [m/s]</input_port>
      <input_port name="p_bg" type="double" default="0.05">the chance of a hit anywhere (false hits)</input_port>
      <input_port name="p_max" type="double" default="1.0">the chance of a hit at the source</input_port>
      <input_port name="hit_length" type="double" default="8.0">how far downwind the chance of a hit falls by 1/e [m]</input_port>
      <input_port name="hit_width" type="double" default="0.3">the plume's half width at the source [m]</input_port>
      <input_port name="hit_spread" type="double" default="0.15">its widening per metre downwind</input_port>
      <input_port name="strong_level" type="double" default="1.5">a reading this far above the flight's lowest filtered reading is a strong hit [signal units]</input_port>
      <input_port name="strong_length" type="double" default="1.5">how far downwind the chance of a strong hit falls by 1/e [m]</input_port>
      <input_port name="strong_width" type="double" default="0.3">the strong hits' half width at the source [m]</input_port>
      <input_port name="evidence" type="double" default="0.3">the weight of one observation (its likelihood to this power): consecutive ones are not independent, the plume's meander lasting seconds</input_port>
      <input_port name="declare_radius" type="double" default="0.5">near_mass is the posterior's mass this close to the drone [m]</input_port>
    </Action>
    <Condition ID="ObstacleNear">
      <input_port name="obst_threshold" type="double" default="0.5">an obstacle closer than this on any horizontal beam triggers avoidance [m]</input_port>
    </Condition>
    <Condition ID="PlumeSourceNear">
      <input_port name="near_level" type="double" default="2.0">a reading this far above the flight's lowest filtered reading is strong [signal units]</input_port>
      <input_port name="near_window" type="int" default="30">the readings the share is taken over</input_port>
      <input_port name="near_hits" type="int" default="24">strong readings among the last near_window that declare the source near</input_port>
      <input_port name="near_peak" type="double" default="0.9">the latest reading above the lowest, as a share of the window's highest, at least</input_port>
    </Condition>
    <Action ID="SourceDeclared">
      <input_port name="land_velocity" type="double" default="0.2">descent speed [m/s]</input_port>
    </Action>
    <Condition ID="SourceLikely">
      <input_port name="declare_mass" type="double" default="0.5">the posterior's mass near the drone that declares the source</input_port>
    </Condition>
    <Action ID="TakeOff">
      <input_port name="height" type="double" default="0.3">flight height (the paper flew at 0.3 m) [m]</input_port>
      <input_port name="climb_velocity" type="double" default="0.3">climb speed [m/s]</input_port>
    </Action>
  </TreeNodesModel>
</root>
