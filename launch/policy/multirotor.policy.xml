<?xml version="1.0" encoding="UTF-8"?>
<!--
  The shipped SROS2 policy of the node set (docs/security.md), in the format of
  `ros2 security create_permission` (sros2 policy 0.2.0): one enclave per
  participant of ours and /operator. Topic and service names are relative
  to the profile's namespace unless absolute; `*` is a glob (as in the DDS
  permissions document it becomes). `multirotor_launch security
  create-keystore` makes every enclave here; `create-permission DIR /NAME
  FILE` takes a file of this format.

  Phase 1 (issue 27): every participant of ours may publish and subscribe
  every topic of the node set and serve and call its services (land and
  the parameter services); /operator subscribes to every topic, publishes
  only fault_set, flight_state, goal_pose, disturbance, wind (and its
  /rosout) and calls services (land, parameters). Narrowing each node to
  exactly the topics it uses is open.
-->
<policy version="0.2.0">
  <enclaves>
    <enclave path="/plant_node">
      <profiles>
        <profile ns="/" node="plant_node">
          <topics publish="ALLOW" subscribe="ALLOW">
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
          <services reply="ALLOW" request="ALLOW">
            <service>*</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/allocator_node">
      <profiles>
        <profile ns="/" node="allocator_node">
          <topics publish="ALLOW" subscribe="ALLOW">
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
          <services reply="ALLOW" request="ALLOW">
            <service>*</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/stabilizer_node">
      <profiles>
        <profile ns="/" node="stabilizer_node">
          <topics publish="ALLOW" subscribe="ALLOW">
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
          <services reply="ALLOW" request="ALLOW">
            <service>*</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/detector_node">
      <profiles>
        <profile ns="/" node="detector_node">
          <topics publish="ALLOW" subscribe="ALLOW">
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
          <services reply="ALLOW" request="ALLOW">
            <service>*</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/bag_record">
      <profiles>
        <profile ns="/" node="bag_record">
          <topics publish="ALLOW" subscribe="ALLOW">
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
          <services reply="ALLOW" request="ALLOW">
            <service>*</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/bag_play">
      <profiles>
        <profile ns="/" node="bag_play">
          <topics publish="ALLOW" subscribe="ALLOW">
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
          <services reply="ALLOW" request="ALLOW">
            <service>*</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/multirotor_launch">
      <profiles>
        <profile ns="/" node="multirotor_launch">
          <topics publish="ALLOW" subscribe="ALLOW">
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
          <services reply="ALLOW" request="ALLOW">
            <service>*</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/loop_bench">
      <profiles>
        <profile ns="/" node="loop_bench">
          <topics publish="ALLOW" subscribe="ALLOW">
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
          <services reply="ALLOW" request="ALLOW">
            <service>*</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/multirotor_foxglove">
      <profiles>
        <profile ns="/" node="multirotor_foxglove">
          <topics publish="ALLOW" subscribe="ALLOW">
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
          <services reply="ALLOW" request="ALLOW">
            <service>*</service>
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
          <services request="ALLOW">
            <service>*</service>
          </services>
        </profile>
      </profiles>
    </enclave>
  </enclaves>
</policy>
