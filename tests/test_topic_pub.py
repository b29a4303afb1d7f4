"""topic_pub: YAML to messages, as `ros2 topic pub` (pure Python, no DDS)."""

import math

import pytest

from topic_pub import MessageFieldError, get_message_class, make_message


def test_fault_set_from_yaml():
    msg = make_message("multirotor_msgs/msg/FaultSet", "{failed_motors: [1]}")
    assert type(msg).__name__ == "FaultSet"
    assert list(msg.failed_motors) == [1]


def test_defaults_for_missing_fields_and_empty_yaml():
    for values in ("", "{}", None):
        msg = make_message("multirotor_msgs/msg/FlightState", values)
        assert (msg.theta, msg.phi, msg.c) == (0.0, 0.0, 0.0)
    msg = make_message("multirotor_msgs/msg/FlightState", "{theta: 0.0873, c: 1}")
    assert msg.theta == pytest.approx(0.0873)
    assert isinstance(msg.c, float) and msg.c == 1.0
    assert msg.phi == 0.0


def test_yaml_1_1_exponent_without_dot():
    msg = make_message("multirotor_msgs/msg/FlightState", "{theta: 1e-3, phi: -2.5E2}")
    assert msg.theta == pytest.approx(1e-3) and msg.phi == -250.0


def test_nested_messages_constants_and_arrays():
    cls = get_message_class("multirotor_msgs/msg/Allocation")
    msg = make_message(cls, """
        header: {frame_id: base_link, stamp: {sec: 3, nanosec: 5}}
        frame: hexa
        failed_motors: [1, 4]
        fault_type: 2
        flight_state: {theta: 0.1, phi_ddot: -1}
        rpm: [5000, 0, 5100.5, 0, 4900, 5000]
    """)
    assert msg.fault_type == cls.TYPE_II
    assert msg.header.frame_id == "base_link"
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (3, 5)
    assert msg.flight_state.theta == 0.1 and msg.flight_state.phi_ddot == -1.0
    assert list(msg.rpm) == [5000.0, 0.0, 5100.5, 0.0, 4900.0, 5000.0]
    assert list(msg.u) == []


def test_array_of_messages_and_other_packages():
    msg = make_message("tf2_msgs/msg/TFMessage", """
        transforms:
          - {header: {frame_id: world}, child_frame_id: base_link,
             transform: {translation: {z: 3}, rotation: {w: 1}}}
          - child_frame_id: rotor_1
    """)
    assert [t.child_frame_id for t in msg.transforms] == ["base_link", "rotor_1"]
    assert msg.transforms[0].transform.translation.z == 3.0
    wrench = make_message("geometry_msgs/Wrench", {"force": {"x": 1.5}, "torque": {"z": -0.25}})
    assert (wrench.force.x, wrench.torque.z) == (1.5, -0.25)


def test_stamps_now_and_auto():
    msg = make_message("multirotor_msgs/msg/MotorSpeeds", "{header: auto, rpm: [1, 2]}")
    assert msg.header.stamp.sec > 1_600_000_000
    from builtin_interfaces.msg import Time

    msg = make_message("std_msgs/msg/Header", "{stamp: now, frame_id: x}",
                       now=lambda: Time(sec=7))
    assert msg.stamp.sec == 7 and msg.frame_id == "x"


@pytest.mark.parametrize("type_str, values, words", [
    ("multirotor_msgs/msg/FaultSet", "{failed: [1]}", ["no field 'failed'", "failed_motors"]),
    ("multirotor_msgs/msg/Allocation", "{flight_state: {tehta: 1}}",
     ["flight_state.tehta", "theta"]),
    ("multirotor_msgs/msg/FaultSet", "{failed_motors: [256]}", ["failed_motors"]),
    ("multirotor_msgs/msg/FaultSet", "{failed_motors: [1.5]}", ["failed_motors[0]", "integer"]),
    ("multirotor_msgs/msg/FaultSet", "{failed_motors: 1}", ["expected a list"]),
    ("multirotor_msgs/msg/FlightState", "{theta: fast}", ["theta", "number"]),
    ("multirotor_msgs/msg/StabilizerStatus", "{active: 1}", ["active", "true or false"]),
    ("multirotor_msgs/msg/Allocation", "{flight_state: 3}", ["flight_state", "mapping"]),
    ("multirotor_msgs/msg/FaultSet", "[1, 2]", ["mapping"]),
    ("multirotor_msgs/msg/FaultSet", "{failed_motors: [1", ["invalid YAML"]),
])
def test_clear_errors(type_str, values, words):
    with pytest.raises(MessageFieldError) as e:
        make_message(type_str, values)
    for w in words:
        assert w in str(e.value)


@pytest.mark.parametrize("type_str", [
    "multirotor_msgs/msg/NoSuchThing", "no_such_pkg/msg/X", "FaultSet", "a/srv/B",
])
def test_bad_type_strings(type_str):
    with pytest.raises(ValueError):
        get_message_class(type_str)


def test_fixed_size_arrays():
    # geometry_msgs/PoseWithCovariance has float64[36] covariance.
    msg = make_message("geometry_msgs/msg/PoseWithCovariance", {"covariance": [1] * 36})
    assert len(msg.covariance) == 36 and math.isclose(msg.covariance[0], 1.0)
    with pytest.raises(MessageFieldError, match="exactly 36"):
        make_message("geometry_msgs/msg/PoseWithCovariance", {"covariance": [1, 2]})
