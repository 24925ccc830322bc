<?xml version="1.0" encoding="UTF-8"?>
<!-- bt-seek tree file (BehaviorTree.CPP v4). <BtSeekConfig> holds the run configuration;
     BehaviorTree.CPP ignores it. The Script in <Sequence name="BtSeekParameters"> puts the
     parameters on the blackboard, where BT.CPP's {key} ports read them. See docs/xml.md. -->
<root BTCPP_format="4" main_tree_to_execute="plume-cast-tuned-3">
  <BtSeekConfig name="plume-cast-tuned-3" description="plume-cast tuned for three drones searching alone on seeds 0-199 (bt-seek tune, 60 trials, success and SPL), the swarm baseline." version="1">
    <sensor type="gas" wind_dir="'{wind_dir}'" />
    <world type="sim" />
    <scenario drones="3" drone_spacing="0.5" arena="[10.0, 6.0]" source="[1.5, 3.0]" start_distance="[2.0, 5.0]" start_bearing="[-20.0, 20.0]" success_radius="0.5" />
    <run tick_hz="10" max_time="420" />
  </BtSeekConfig>
  <BehaviorTree ID="plume-cast-tuned-3">
    <Sequence name="BtSeekParameters">
      <Script code="wind_dir:=0.0; rise_level:=0.06976; surge_speed:=0.2094; surge_time:=6.584; cast_speed:=0.2724; cast_leg:=1.385; cast_growth:=0.9743; on_blocked:='turn'; approach_level:=3.427; approach_speed:=0.2237; cast_drift:=0.07985; near_level:=3.685; near_window:=30; near_hits:=22; near_peak:=0.6306; obst_threshold:=0.35; fwd_velocity:=0.3; ao_time:=0.5; window:=30" />
      <Sequence name="mission">
        <TakeOff height="0.3" />
        <Repeat name="keep seeking" num_cycles="-1">
          <ReactiveFallback name="seek loop">
            <ReactiveSequence name="at source?">
              <PlumeSourceNear near_level="{near_level}" near_window="{near_window}" near_hits="{near_hits}" near_peak="{near_peak}" />
              <SourceDeclared />
            </ReactiveSequence>
            <Sequence name="avoid">
              <ObstacleNear obst_threshold="{obst_threshold}" />
              <AvoidObstacle fwd_velocity="{fwd_velocity}" obst_threshold="{obst_threshold}" ao_time="{ao_time}" />
            </Sequence>
            <CastAndSurge wind_dir="{wind_dir}" rise_level="{rise_level}" surge_speed="{surge_speed}" surge_time="{surge_time}" approach_level="{approach_level}" approach_speed="{approach_speed}" cast_speed="{cast_speed}" cast_leg="{cast_leg}" cast_growth="{cast_growth}" cast_drift="{cast_drift}" on_blocked="{on_blocked}" />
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
    <Action ID="CastAndSurge">
      <input_port name="wind_dir" type="double" default="0.0">where the wind blows toward, counter-clockwise from +x (the gas sensor's wind_dir) [deg]</input_port>
      <input_port name="rise_level" type="double" default="0.2">a reading this far above the moving average (the window's) is a hit: a burst's onset, which the sensor's fast response shows and its slow recovery does not [signal units]</input_port>
      <input_port name="surge_speed" type="double" default="0.3">the upwind surge's speed [m/s]</input_port>
      <input_port name="surge_time" type="double" default="2.0">how long a surge lasts after the last hit [s]</input_port>
      <input_port name="approach_level" type="double" default="2.0">above the flight's lowest filtered reading by this, the source is near: surge slowly [signal units]</input_port>
      <input_port name="approach_speed" type="double" default="0.1">the surge's speed near the source (the sensor lags: a fast drone flies past it) [m/s]</input_port>
      <input_port name="cast_speed" type="double" default="0.3">the crosswind cast's speed [m/s]</input_port>
      <input_port name="cast_leg" type="double" default="0.6">the first cast leg's length [m]</input_port>
      <input_port name="cast_growth" type="double" default="0.5">how much longer each cast leg is than the one before (a share)</input_port>
      <input_port name="max_leg" type="double" default="4.0">the longest cast leg [m]</input_port>
      <input_port name="cast_drift" type="double" default="0.1">downwind drift while casting (negative: upwind) [m/s]</input_port>
      <input_port name="search" type="std::string" default="cast">how a lost plume is searched for: crosswind casts, or an outward spiral about where it was lost (spiral-surge)</input_port>
      <input_port name="spiral_gap" type="double" default="1.0">the spiral's distance between turns [m]</input_port>
      <input_port name="on_blocked" type="std::string" default="keep">a cast leg an avoidance cut short: start it again the same way (keep), or go back the other way, the leg as long (turn: a wall or an obstacle is there)</input_port>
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
    <Action ID="TakeOff">
      <input_port name="height" type="double" default="0.3">flight height (the paper flew at 0.3 m) [m]</input_port>
      <input_port name="climb_velocity" type="double" default="0.3">climb speed [m/s]</input_port>
    </Action>
  </TreeNodesModel>
</root>
