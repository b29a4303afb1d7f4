<?xml version="1.0" encoding="UTF-8"?>
<!--
  The shipped SROS2 policy of the node set (docs/security.md), in the format of
  `ros2 security create_permission` (sros2 policy 0.2.0): one enclave per
  participant of ours and /operator. Names are relative to the profile's
  namespace unless absolute; `*` is a glob (as in the DDS permissions
  document it becomes). `multirotor_launch security create-keystore` makes
  every enclave here; `create-permission DIR /NAME FILE` takes a file of
  this format.

  Each participant may publish and subscribe exactly the topics it uses
  (read off the code and the ROS graph of the default flight and of the
  detect, record and foxglove ones), both names where the launcher remaps one
  (fault_set / detected_fault_set, state / state_gated), /rosout and
  /parameter_events, reads /clock (every ros2-client node's spinner makes
  the topic, for use_sim_time), serves its own parameter services (NODE/*) and the
  services it serves (land). The recorder reads and bag play writes every
  topic of the node set; the Foxglove bridge reads them all, writes
  goal_pose and calls land (for its clients, only with its parameter
  secured_client_publish:=true; never fault_set under security). /operator reads every
  topic, writes fault_set, flight_state, goal_pose, disturbance and wind,
  and calls services (land, parameters).
-->
<policy version="0.2.0">
  <enclaves>
    <enclave path="/plant_node">
      <profiles>
        <profile ns="/" node="plant_node">
          <topics publish="ALLOW">
            <topic>state</topic>
            <topic>state_truth</topic>
            <topic>imu</topic>
            <topic>esc_telemetry</topic>
            <topic>/clock</topic>
            <topic>/tf</topic>
            <topic>/tf_static</topic>
            <topic>pose</topic>
            <topic>markers</topic>
            <topic>robot_description</topic>
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/clock</topic>
            <topic>allocation</topic>
            <topic>disturbance</topic>
            <topic>fault_set</topic>
            <topic>motor_command</topic>
            <topic>wind</topic>
          </topics>
          <services reply="ALLOW">
            <service>plant_node/*</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/allocator_node">
      <profiles>
        <profile ns="/" node="allocator_node">
          <topics publish="ALLOW">
            <topic>allocation</topic>
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/clock</topic>
            <topic>fault_set</topic>
            <topic>detected_fault_set</topic>
            <topic>flight_state</topic>
          </topics>
          <services reply="ALLOW">
            <service>allocator_node/*</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/stabilizer_node">
      <profiles>
        <profile ns="/" node="stabilizer_node">
          <topics publish="ALLOW">
            <topic>motor_command</topic>
            <topic>stabilizer/status</topic>
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/clock</topic>
            <topic>allocation</topic>
            <topic>goal_pose</topic>
            <topic>state</topic>
            <topic>state_gated</topic>
          </topics>
          <services reply="ALLOW">
            <service>land</service>
            <service>stabilizer_node/*</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/detector_node">
      <profiles>
        <profile ns="/" node="detector_node">
          <topics publish="ALLOW">
            <topic>detected_fault_set</topic>
            <topic>detector/status</topic>
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/clock</topic>
            <topic>imu</topic>
            <topic>motor_command</topic>
            <topic>state</topic>
          </topics>
          <services reply="ALLOW">
            <service>detector_node/*</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/bag_record">
      <profiles>
        <profile ns="/" node="bag_record">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>fault_set</topic>
            <topic>flight_state</topic>
            <topic>allocation</topic>
            <topic>motor_command</topic>
            <topic>state</topic>
            <topic>state_gated</topic>
            <topic>stabilizer/status</topic>
            <topic>disturbance</topic>
            <topic>wind</topic>
            <topic>/clock</topic>
            <topic>/tf</topic>
            <topic>/tf_static</topic>
            <topic>robot_description</topic>
            <topic>pose</topic>
            <topic>markers</topic>
            <topic>goal_pose</topic>
            <topic>imu</topic>
            <topic>state_truth</topic>
            <topic>esc_telemetry</topic>
            <topic>detected_fault_set</topic>
            <topic>detector/status</topic>
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/bag_play">
      <profiles>
        <profile ns="/" node="bag_play">
          <topics publish="ALLOW">
            <topic>fault_set</topic>
            <topic>flight_state</topic>
            <topic>allocation</topic>
            <topic>motor_command</topic>
            <topic>state</topic>
            <topic>state_gated</topic>
            <topic>stabilizer/status</topic>
            <topic>disturbance</topic>
            <topic>wind</topic>
            <topic>/clock</topic>
            <topic>/tf</topic>
            <topic>/tf_static</topic>
            <topic>robot_description</topic>
            <topic>pose</topic>
            <topic>markers</topic>
            <topic>goal_pose</topic>
            <topic>imu</topic>
            <topic>state_truth</topic>
            <topic>esc_telemetry</topic>
            <topic>detected_fault_set</topic>
            <topic>detector/status</topic>
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/clock</topic>
          </topics>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/multirotor_launch">
      <profiles>
        <profile ns="/" node="multirotor_launch">
          <topics publish="ALLOW">
            <topic>fault_set</topic>
            <topic>state_gated</topic>
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/clock</topic>
            <topic>allocation</topic>
            <topic>detector/status</topic>
            <topic>stabilizer/status</topic>
            <topic>state</topic>
            <topic>state_truth</topic>
          </topics>
          <services reply="ALLOW">
            <service>multirotor_launch/*</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/loop_bench">
      <profiles>
        <profile ns="/" node="loop_bench_observer">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/clock</topic>
            <topic>state</topic>
            <topic>motor_command</topic>
          </topics>
          <services reply="ALLOW">
            <service>loop_bench_observer/*</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/multirotor_foxglove">
      <profiles>
        <profile ns="/" node="multirotor_foxglove">
          <topics publish="ALLOW">
            <topic>goal_pose</topic>
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>fault_set</topic>
            <topic>flight_state</topic>
            <topic>allocation</topic>
            <topic>motor_command</topic>
            <topic>state</topic>
            <topic>state_gated</topic>
            <topic>stabilizer/status</topic>
            <topic>disturbance</topic>
            <topic>wind</topic>
            <topic>/clock</topic>
            <topic>/tf</topic>
            <topic>/tf_static</topic>
            <topic>robot_description</topic>
            <topic>pose</topic>
            <topic>markers</topic>
            <topic>goal_pose</topic>
            <topic>imu</topic>
            <topic>state_truth</topic>
            <topic>esc_telemetry</topic>
            <topic>detected_fault_set</topic>
            <topic>detector/status</topic>
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <services reply="ALLOW">
            <service>multirotor_foxglove/*</service>
          </services>
          <services request="ALLOW">
            <service>land</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/operator">
      <profiles>
        <profile ns="/" node="operator">
          <topics publish="ALLOW">
            <topic>fault_set</topic>
            <topic>flight_state</topic>
            <topic>goal_pose</topic>
            <topic>disturbance</topic>
            <topic>wind</topic>
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>fault_set</topic>
            <topic>flight_state</topic>
            <topic>allocation</topic>
            <topic>motor_command</topic>
            <topic>state</topic>
            <topic>state_gated</topic>
            <topic>stabilizer/status</topic>
            <topic>disturbance</topic>
            <topic>wind</topic>
            <topic>/clock</topic>
            <topic>/tf</topic>
            <topic>/tf_static</topic>
            <topic>robot_description</topic>
            <topic>pose</topic>
            <topic>markers</topic>
            <topic>goal_pose</topic>
            <topic>imu</topic>
            <topic>state_truth</topic>
            <topic>esc_telemetry</topic>
            <topic>detected_fault_set</topic>
            <topic>detector/status</topic>
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <services reply="ALLOW">
            <service>operator/*</service>
          </services>
          <services request="ALLOW">
            <service>*</service>
          </services>
        </profile>
      </profiles>
    </enclave>
  </enclaves>
</policy>
