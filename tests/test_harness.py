"""The harness itself: domain ids, rclpy loopback, launched processes."""

import os
import shutil
import signal
import sys

import pytest

import harness
from harness import ROOT

TOPIC_PUB = str(ROOT / "tests" / "topic_pub.py")


def test_inside_private_network_namespace():
    assert harness.network_namespace_problem() is None
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"


def test_domain_ids_differ_for_100_tests(domain_id):
    assert os.environ["ROS_DOMAIN_ID"] == str(domain_id)
    ids = {harness.next_domain_id() for _ in range(100)}
    assert len(ids) == 100 and min(ids) >= 1 and max(ids) <= 100


def test_rclpy_loopback_fault_set(ros):
    """FaultSet from one node to another within the test."""
    from multirotor_msgs.msg import FaultSet

    received = ros.subscribe(FaultSet, "fault_set")
    talker = ros.create_node("talker")
    pub = ros.publisher(FaultSet, "fault_set", node=talker)
    ros.wait_for_match(pub)
    assert ros.wait_for_subscribers("fault_set") >= 1
    pub.publish(FaultSet(failed_motors=[1, 3]))
    ros.wait_for(lambda: received, 5, what="a FaultSet")
    assert list(received[0].failed_motors) == [1, 3]


def test_launched_topic_pub_reaches_the_test(ros, launch, domain_id):
    """Two processes: topic_pub.py publishes FaultSet and Wrench, the test receives."""
    from geometry_msgs.msg import Wrench
    from multirotor_msgs.msg import FaultSet

    faults = ros.subscribe(FaultSet, "fault_set")
    wrenches = ros.subscribe(Wrench, "disturbance")
    # Keep alive 1 s, not the CLI's 0.1 s. `-w 1` waits until the publisher
    # has matched our subscription; our subscription may match the publisher
    # only after the publish, and then needs the publisher to answer its
    # request, which an rclpy publisher sometimes does only after about 0.4 s
    # (docs/transport.md, "What `-w 1` still rests on"). With 0.1 s a
    # fresh-clone CI run once missed one of these messages (ci31, 2026-12-25).
    p1 = launch([sys.executable, TOPIC_PUB, "--once", "--keep-alive", "1.0", "fault_set",
                 "multirotor_msgs/msg/FaultSet", "{failed_motors: [2, 5]}"], name="pub_fault")
    p2 = launch([sys.executable, TOPIC_PUB, "--times", "3", "--rate", "20", "--keep-alive", "1.0",
                 "disturbance", "geometry_msgs/msg/Wrench",
                 "{force: {x: 1.5}, torque: {z: -0.25}}"], name="pub_wrench")
    ros.wait_for(lambda: faults and len(wrenches) >= 3, 15, what="FaultSet and 3 Wrench")
    assert list(faults[0].failed_motors) == [2, 5]
    assert (wrenches[0].force.x, wrenches[0].torque.z) == (1.5, -0.25)
    assert p1.wait(10) == 0 and p2.wait(10) == 0
    assert ros.node.get_parameter("use_sim_time").value is False


def test_launch_environment_logs_and_stop(launch, wait_for, domain_id):
    p = launch([sys.executable, "-c",
                "import os, signal, time\n"
                "signal.signal(signal.SIGINT, signal.SIG_IGN)\n"
                "print('domain', os.environ['ROS_DOMAIN_ID'], os.environ['EXTRA'], flush=True)\n"
                "time.sleep(60)"], name="stubborn", env={"EXTRA": "yes"})
    m = p.wait_for_output(r"domain (\d+) yes", timeout=10)
    assert int(m.group(1)) == domain_id
    assert p.stdout_path.exists() and p.alive()
    # It ignores SIGINT, so stop() has to escalate to SIGTERM, and the report
    # says where its threads were when SIGINT was not enough.
    assert p.stop(sigint_timeout=0.5) == -signal.SIGTERM
    assert wait_for(lambda: not p.alive(), 1)
    assert "still running after SIGINT; its threads then:" in p.describe(), p.describe()
    if shutil.which("gdb"):
        assert "#0 " in p.stacks and "sleep" in p.stacks, p.stacks


def test_a_command_that_hangs_fails_with_its_stacks():
    done = harness.run_or_stacks([sys.executable, "-c", "print('ok')"], timeout=10)
    assert (done.returncode, done.stdout) == (0, "ok\n")
    with pytest.raises(AssertionError, match="still running after 0.5 s; killed") as e:
        harness.run_or_stacks([sys.executable, "-c", "import time; time.sleep(60)"], timeout=0.5)
    if shutil.which("gdb"):
        assert "#0 " in str(e.value) and "sleep" in str(e.value), str(e.value)


def test_a_launchers_report_shows_its_nodes_logs_and_which_logged_nothing(tmp_path):
    (tmp_path / "plant_node.log").write_text("".join(f"line {i}\n" for i in range(100)))
    (tmp_path / "allocator_node.log").write_text("")
    report = harness.child_logs(["multirotor_launch", "--log-dir", str(tmp_path)], lines=3)
    assert "--- allocator_node.log (last 3 lines) ---\n(nothing logged)" in report, report
    assert "--- plant_node.log (last 3 lines) ---\nline 97\nline 98\nline 99" in report, report
    assert "line 96" not in report
    assert harness.child_logs(["plant_node", "--ros-args"]) == ""


def test_wait_for_times_out_with_a_message():
    with pytest.raises(harness.WaitTimeout, match="the impossible"):
        harness.wait_for(lambda: False, 0.1, what="the impossible")
    assert harness.wait_for(lambda: 0, 0.05, raise_on_timeout=False) == 0


def test_topic_pub_cli_rejects_unknown_field(launch):
    p = launch([sys.executable, TOPIC_PUB, "--once", "fault_set",
                "multirotor_msgs/msg/FaultSet", "{motors: [1]}"])
    assert p.wait(10) == 2
    assert "no field 'motors'" in p.stderr()
