<?xml version="1.0" encoding="UTF-8"?>
<!-- bt-seek tree file (BehaviorTree.CPP v4). <BtSeekConfig> holds the run configuration;
     BehaviorTree.CPP ignores it. The Script in <Sequence name="BtSeekParameters"> puts the
     parameters on the blackboard, where BT.CPP's {key} ports read them. See docs/xml.md. -->
<root BTCPP_format="4" main_tree_to_execute="swarm-ble-fit">
  <BtSeekConfig name="swarm-ble-fit" description="Three drones seek a BLE transmitter as ble-fit.yaml does, each fitting the path loss to every drone's shared readings." version="1">
    <sensor type="ble_rssi" board="dev_board" window="1.0" />
    <world type="sim" />
    <scenario drones="3" drone_spacing="2.0" radio="{loss: 0.0, range_m: 20.0, latency_s: 0.005, budget_hz: 20.0}" arena="[70.0, 70.0]" source="[35.0, 35.0]" start_distance="[10.0, 20.0]" success_radius="5.0" random_obstacles="{count: 6, size: [0.3, 1.0], placement: uniform, clearance: 5.0, gap: 3.0}" />
    <run tick_hz="10" max_time="420" />
  </BtSeekConfig>
  <BehaviorTree ID="swarm-ble-fit">
    <Sequence name="BtSeekParameters">
      <Script code="stop_threshold:=-64.0; fwd_velocity:=1.0; run_time:=4.0; ao_time:=1.0; ao_angle:=30.0; obst_threshold:=1.0; window:=4; fit_model:='log'; fit_slope:=13.3; grid_half:=25.0; grid_cells:=24; min_samples:=10; arrive_radius:=3.0" />
      <Sequence name="mission">
        <TakeOff height="0.3" />
        <Repeat name="keep seeking" num_cycles="-1">
          <ReactiveSequence name="sense and seek">
            <ShareReading />
            <FitSourceTeam fit_model="{fit_model}" fit_slope="{fit_slope}" grid_half="{grid_half}" grid_cells="{grid_cells}" min_samples="{min_samples}" />
            <ReactiveFallback name="seek loop">
              <ReactiveSequence name="at source?">
                <SignalAbove stop_threshold="{stop_threshold}" />
                <SourceDeclared />
              </ReactiveSequence>
              <Sequence name="avoid">
                <ObstacleNear obst_threshold="{obst_threshold}" />
                <AvoidObstacle fwd_velocity="{fwd_velocity}" obst_threshold="{obst_threshold}" ao_time="{ao_time}" ao_angle="{ao_angle}" />
              </Sequence>
              <Fallback name="head, run or tumble">
                <Sequence name="towards the estimate">
                  <FaceEstimate fwd_velocity="{fwd_velocity}" arrive_radius="{arrive_radius}" />
                  <Run name="run to estimate" fwd_velocity="{fwd_velocity}" run_time="{run_time}" />
                </Sequence>
                <Sequence name="improving">
                  <SignalImproved />
                  <Run fwd_velocity="{fwd_velocity}" run_time="{run_time}" />
                </Sequence>
                <Sequence name="tumbling">
                  <Tumble fwd_velocity="{fwd_velocity}" />
                  <Run name="run after tumble" fwd_velocity="{fwd_velocity}" run_time="{run_time}" />
                </Sequence>
              </Fallback>
            </ReactiveFallback>
          </ReactiveSequence>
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
    <Action ID="FaceEstimate">
      <input_port name="fwd_velocity" type="double" default="0.1">forward speed of a run (the strafe speed when avoiding) [m/s]</input_port>
      <input_port name="turn_rate" type="double" default="90.0">yaw rate of turns [deg/s]</input_port>
      <input_port name="turn_gain" type="double" default="4.0">yaw rate per radian still to turn, below turn_rate [1/s]</input_port>
      <input_port name="arrive_radius" type="double" default="0.1">a return to a remembered point ends this close to it [m]</input_port>
    </Action>
    <Action ID="FitSourceTeam">
      <input_port name="fit_model" type="std::string" default="log">the field's shape: log-distance path loss (BLE), an exponential decay (heat), or the inverse square of a light above the sensor's plane</input_port>
      <input_port name="fit_length" type="double" default="0.5">the decay length (fit_model exp), or the light's height (fit_model inverse) [m]</input_port>
      <input_port name="fit_slope" type="double" default="0.0">the shape's coefficient, where the sensor's model gives it (BLE: 10 n, the path-loss exponent); 0: fitted too [signal units]</input_port>
      <input_port name="grid_half" type="double" default="25.0">half the width of the square of candidate source positions [m]</input_port>
      <input_port name="grid_cells" type="int" default="24">candidate positions per side</input_port>
      <input_port name="min_samples" type="int" default="10">readings needed before the estimate is used</input_port>
    </Action>
    <Condition ID="ObstacleNear">
      <input_port name="obst_threshold" type="double" default="0.5">an obstacle closer than this on any horizontal beam triggers avoidance [m]</input_port>
    </Condition>
    <Action ID="Run">
      <input_port name="fwd_velocity" type="double" default="0.1">forward speed of a run (the strafe speed when avoiding) [m/s]</input_port>
      <input_port name="run_time" type="double" default="1.0">how long one run lasts [s]</input_port>
    </Action>
    <Condition ID="ShareReading" />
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
