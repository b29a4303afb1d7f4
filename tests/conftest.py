"""pytest fixtures for the ROS 2 side. Run the tests with scripts/run_pytests.sh
(which sources install/setup.sh and runs pytest inside scripts/netns); pytest
refuses to start outside the private network namespace.

Fixtures (each test gets its own, torn down at its end):
- `domain_id` (autouse): a ROS_DOMAIN_ID unique to the test, exported to the
  test's environment, so rclpy and every launched process use it.
- `ros`: a `harness.Ros` on that domain: `ros.node`, `ros.create_node(name)`,
  `ros.subscribe(Type, topic)`, `ros.publisher(Type, topic)`, `ros.spin(s)`,
  `ros.wait_for(pred, timeout)`, `ros.wait_for_subscribers(topic, n, timeout)`,
  `ros.wait_for_publishers(...)`, `ros.wait_for_match(endpoint, n, timeout)`.
  `node` is `ros.node`.
- `launch(cmd, name=None, env=None, cwd=None)` -> `harness.Process`: starts a
  process with the test's environment, stdout/stderr to files under the test's
  tmp_path/logs; stopped with SIGINT, then SIGTERM, then SIGKILL at teardown.
  When the test fails, the processes are stopped first and their logs are
  attached to the failure report.
- `wait_for(pred, timeout)`: polls; spins the `ros` executor when the test uses `ros`.
- `wait_for_subscribers(topic, n, timeout)`, `wait_for_publishers(...)`: the
  `ros` methods.

Endpoint matching: a message published before its subscriber has matched is
lost (volatile QoS). Wait for a match before publishing the first message.
"""

from __future__ import annotations

import os
import re

import subprocess

import pytest

import harness


def pytest_configure(config):
    problem = harness.network_namespace_problem()
    if problem:
        raise pytest.UsageError(
            f"refusing to run: {problem}. DDS discovery would reach the real network. "
            "Run the tests with scripts/run_pytests.sh (or inside scripts/netns).")
    config.addinivalue_line("markers", "slow: takes more than a few seconds")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    rep = outcome.get_result()
    setattr(item, f"rep_{rep.when}", rep)
    launcher = getattr(item, "_launcher", None)
    if launcher is not None and launcher.processes and rep.failed and rep.when in ("setup", "call"):
        # Stop them now so that the report has their last words and exit codes.
        launcher.stop_all()
        for title, text in launcher.report():
            rep.sections.append((title, text))


@pytest.fixture(autouse=True)
def domain_id(monkeypatch, tmp_path):
    """The test's ROS_DOMAIN_ID (also exported; rcl logs go under tmp_path)."""
    value = harness.next_domain_id()
    monkeypatch.setenv("ROS_DOMAIN_ID", str(value))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    monkeypatch.setenv("ROS_LOG_DIR", str(tmp_path / "ros_log"))
    monkeypatch.setenv("PYTHONUNBUFFERED", "1")
    monkeypatch.setenv("RCUTILS_LOGGING_BUFFERED_STREAM", "0")
    return value


@pytest.fixture
def log_dir(tmp_path):
    path = tmp_path / "logs"
    path.mkdir(exist_ok=True)
    return path


@pytest.fixture
def launch(request, log_dir, domain_id):
    launcher = harness.Launcher(log_dir, env=lambda: os.environ)
    request.node._launcher = launcher
    yield launcher
    launcher.stop_all()


def _node_name(request) -> str:
    name = re.sub(r"[^A-Za-z0-9_]", "_", request.node.name)
    if not name[:1].isalpha():
        name = "t_" + name
    return name[:60]


@pytest.fixture
def ros(request, domain_id):
    r = harness.Ros(domain_id, _node_name(request))
    yield r
    r.shutdown()


@pytest.fixture
def node(ros):
    return ros.node


@pytest.fixture
def wait_for(request):
    if "ros" in request.fixturenames:
        return request.getfixturevalue("ros").wait_for
    return harness.wait_for


@pytest.fixture
def wait_for_subscribers(ros):
    return ros.wait_for_subscribers


@pytest.fixture
def wait_for_publishers(ros):
    return ros.wait_for_publishers


@pytest.fixture(scope="session")
def bins():
    """The folder of the built node binaries (see harness.find_binaries)."""
    d, looked = harness.find_binaries()
    if d is None:
        pytest.fail(
            f"the node binaries are not built (looked in {looked}); run "
            "`cargo build --release -p plant_node -p allocator_node -p stabilizer_node "
            "-p multirotor_launch` first")
    return d


@pytest.fixture(scope="module")
def keystore(tmp_path_factory, bins):
    """A keystore of `multirotor_launch security create-keystore` (the CAs
    and every enclave of the node set), one per test module (some tamper with it)."""
    d = tmp_path_factory.mktemp("keystore")
    out = subprocess.run([bins / "multirotor_launch", "security", "create-keystore", d],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert "10 enclaves" in out.stdout, out.stdout
    return d

