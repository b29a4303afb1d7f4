"""Helpers behind the fixtures of conftest.py: the network-namespace guard,
domain ids, polling, launched processes and an rclpy helper.

Tests normally use the fixtures (`ros`, `launch`, `wait_for`, ...); import from
here only for what the fixtures do not cover.
"""

from __future__ import annotations

import itertools
import os
import re
import shlex
import shutil
import signal
import subprocess
import time
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

ROOT = Path(__file__).resolve().parent.parent

# --- the network rule ------------------------------------------------------------


def network_namespace_problem() -> str | None:
    """Why DDS must not be opened here, or None inside scripts/netns."""
    if os.environ.get("MULTIROTOR_NETNS") != "1":
        return "not inside scripts/netns (MULTIROTOR_NETNS is not 1)"
    # /proc/self/net/dev is per network namespace (/sys/class/net is not,
    # unless sysfs is remounted).
    try:
        lines = Path("/proc/self/net/dev").read_text().splitlines()[2:]
    except OSError as e:  # pragma: no cover
        return f"cannot list network interfaces: {e}"
    links = sorted(line.split(":", 1)[0].strip() for line in lines if ":" in line)
    others = [n for n in links if n != "lo"]
    if others:
        return f"this network namespace has interfaces besides lo: {', '.join(others)}"
    return None


# --- domain ids ------------------------------------------------------------------

# 1..100: never 0 (the default that anything started by hand uses), and within
# the range every DDS implementation maps to ports without clashes.
DOMAIN_MIN, DOMAIN_MAX = 1, 100
_domain_counter = itertools.count()


def next_domain_id() -> int:
    """A domain id for the next test: different for up to 100 consecutive
    tests of this process, and offset by the pid so that two pytest runs
    sharing one namespace are unlikely to meet."""
    span = DOMAIN_MAX - DOMAIN_MIN + 1
    return DOMAIN_MIN + (os.getpid() * 37 + next(_domain_counter)) % span


# --- polling ---------------------------------------------------------------------


class WaitTimeout(AssertionError):
    """A wait_for that ran out of time (an AssertionError, so pytest shows it
    as a test failure with the message)."""


def wait_for(predicate: Callable[[], Any], timeout: float = 10.0, *,
             what: str | None = None, interval: float = 0.02,
             spin: Callable[[float], None] | None = None, raise_on_timeout: bool = True):
    """Poll `predicate` until it returns something truthy, and return that.

    `spin(seconds)` is called between polls instead of sleeping (the `ros`
    fixture passes its executor, so that callbacks run while waiting). On
    timeout raise WaitTimeout (or return the last falsy value if
    raise_on_timeout is False).
    """
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        left = deadline - time.monotonic()
        if left <= 0:
            if raise_on_timeout:
                desc = what or getattr(predicate, "__name__", "condition")
                raise WaitTimeout(f"timed out after {timeout} s waiting for {desc}")
            return value
        if spin is not None:
            spin(min(interval, left))
        else:
            time.sleep(min(interval, left))


# --- launched processes ------------------------------------------------------------


def thread_stacks(pid: int, timeout: float = 30.0) -> str:
    """Every thread's stack of a running process (gdb's `thread apply all bt`),
    for a process that hangs: what it waits on, in the test's report. An
    explanation instead when gdb is missing or cannot attach."""
    gdb = shutil.which("gdb")
    if gdb is None:
        return "(no gdb on this machine: no stacks)"
    try:
        out = subprocess.run([gdb, "-p", str(pid), "-batch", "-nx", "-ex", "thread apply all bt"],
                             stdin=subprocess.DEVNULL, capture_output=True, text=True,
                             timeout=timeout)
    except (OSError, subprocess.TimeoutExpired) as e:
        return f"(gdb did not give the stacks: {e})"
    keep = [line for line in out.stdout.splitlines()
            if line.startswith(("Thread ", "#")) or not line.strip()]
    return "\n".join(keep) or f"(gdb printed no stacks)\n{out.stderr[-2000:]}"


def run_or_stacks(cmd: Sequence[str | os.PathLike], *, timeout: float,
                  env: Mapping[str, str] | None = None) -> subprocess.CompletedProcess:
    """subprocess.run(cmd, capture_output=True, text=True) for a command that
    should end by itself; when it does not within `timeout`, its threads'
    stacks go into the TimeoutExpired's message before it is killed."""
    argv = [os.fspath(c) for c in cmd]
    with subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                          stderr=subprocess.PIPE, text=True, env=None if env is None else dict(env),
                          start_new_session=True) as p:
        try:
            out, err = p.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            stacks = thread_stacks(p.pid)
            os.killpg(p.pid, signal.SIGKILL)
            out, err = p.communicate()
            raise AssertionError(
                f"{shlex.join(argv)} still running after {timeout} s; killed.\n"
                f"stderr:\n{err[-3000:]}\nits threads:\n{stacks}") from None
        return subprocess.CompletedProcess(argv, p.returncode, out, err)


class Process:
    """A process started by `launch`, its output going to files."""

    def __init__(self, cmd: Sequence[str], name: str, log_dir: Path,
                 env: Mapping[str, str], cwd: str | os.PathLike | None = None):
        self.cmd = list(cmd)
        self.name = name
        self.stdout_path = log_dir / f"{name}.stdout.log"
        self.stderr_path = log_dir / f"{name}.stderr.log"
        self._out = open(self.stdout_path, "wb")
        self._err = open(self.stderr_path, "wb")
        self.started = time.monotonic()
        try:
            self.popen = subprocess.Popen(
                self.cmd, stdin=subprocess.DEVNULL, stdout=self._out, stderr=self._err,
                env=dict(env), cwd=cwd, start_new_session=True)
        except OSError:
            self._close()
            raise
        self.pid = self.popen.pid
        self.stopped_by_harness = False
        self.stacks: str | None = None

    # state
    @property
    def returncode(self) -> int | None:
        return self.popen.poll()

    def alive(self) -> bool:
        return self.popen.poll() is None

    def assert_alive(self) -> None:
        rc = self.popen.poll()
        assert rc is None, f"{self.name} exited with {rc}:\n{self.tail()}"

    # output
    def stdout(self) -> str:
        return self.stdout_path.read_text(errors="replace")

    def stderr(self) -> str:
        return self.stderr_path.read_text(errors="replace")

    def output(self) -> str:
        return self.stdout() + self.stderr()

    def tail(self, lines: int = 40) -> str:
        parts = []
        for label, text in (("stdout", self.stdout()), ("stderr", self.stderr())):
            body = "\n".join(text.splitlines()[-lines:])
            parts.append(f"--- {self.name} {label} (last {lines} lines) ---\n{body}")
        return "\n".join(parts)

    def wait_for_output(self, pattern: str, timeout: float = 10.0, *,
                        stream: str = "both", spin: Callable[[float], None] | None = None):
        """Wait until `pattern` (a regex) appears in the output; return the match.
        Fails at once if the process exits first without printing it."""
        rx = re.compile(pattern)
        read = {"stdout": self.stdout, "stderr": self.stderr, "both": self.output}[stream]

        def found():
            m = rx.search(read())
            if m:
                return m
            if not self.alive():
                m = rx.search(read())
                if m:
                    return m
                raise AssertionError(
                    f"{self.name} exited with {self.returncode} before printing "
                    f"{pattern!r}:\n{self.tail()}")
            return None

        return wait_for(found, timeout, what=f"{pattern!r} in the output of {self.name}",
                        spin=spin)

    def wait(self, timeout: float = 10.0) -> int:
        """Wait for the process to exit by itself; return its exit code."""
        try:
            return self.popen.wait(timeout)
        except subprocess.TimeoutExpired:
            raise WaitTimeout(f"{self.name} still running after {timeout} s") from None

    # stopping
    def _signal(self, sig: int) -> None:
        try:
            os.killpg(self.popen.pid, sig)
        except ProcessLookupError:
            pass

    def stop(self, sigint_timeout: float = 5.0, sigterm_timeout: float = 3.0) -> int | None:
        """SIGINT (what Ctrl-C sends; nodes shut down cleanly), then SIGTERM,
        then SIGKILL, to the whole process group. Returns the exit code."""
        if self.popen.poll() is None:
            self.stopped_by_harness = True
            for sig, wait in ((signal.SIGINT, sigint_timeout),
                              (signal.SIGTERM, sigterm_timeout),
                              (signal.SIGKILL, 5.0)):
                self._signal(sig)
                try:
                    self.popen.wait(wait)
                    break
                except subprocess.TimeoutExpired:
                    if sig == signal.SIGINT:
                        # a node that does not stop on Ctrl-C hangs somewhere:
                        # where, for the report (describe())
                        self.stacks = thread_stacks(self.popen.pid)
                    continue
        # Leave no stragglers of the group behind (a wrapper's children).
        self._signal(signal.SIGKILL)
        self._close()
        return self.popen.poll()

    def _close(self) -> None:
        for f in (self._out, self._err):
            if not f.closed:
                f.close()

    def describe(self) -> str:
        rc = self.popen.poll()
        state = "running" if rc is None else f"exit code {rc}"
        if rc is not None and rc < 0:
            state = f"killed by {signal.Signals(-rc).name}"
        return (f"{self.name}: {shlex.join(self.cmd)}\n  pid {self.pid}, {state}"
                f"{' (stopped by the harness)' if self.stopped_by_harness else ''}\n"
                f"  logs: {self.stdout_path}\n        {self.stderr_path}"
                + (f"\n  still running after SIGINT; its threads then:\n{self.stacks}"
                   if self.stacks else ""))


class Launcher:
    """Starts processes for one test and stops them all at its end."""

    def __init__(self, log_dir: Path, env: Callable[[], Mapping[str, str]]):
        self.log_dir = log_dir
        self._env = env
        self.processes: list[Process] = []

    def __call__(self, cmd: str | Sequence[str], name: str | None = None, *,
                 env: Mapping[str, str] | None = None,
                 cwd: str | os.PathLike | None = None) -> Process:
        """Start `cmd` (a list, or a string split like a shell would) with the
        test's environment (its ROS_DOMAIN_ID included) plus `env`."""
        argv = shlex.split(cmd) if isinstance(cmd, str) else [os.fspath(c) for c in cmd]
        if not argv:
            raise ValueError("launch: empty command")
        base = re.sub(r"[^A-Za-z0-9_.-]+", "_", name or Path(argv[0]).name)
        taken = {p.name for p in self.processes}
        unique, i = base, 1
        while unique in taken:
            i += 1
            unique = f"{base}-{i}"
        full_env = dict(self._env())
        if env:
            full_env.update(env)
        proc = Process(argv, unique, self.log_dir, full_env, cwd=cwd)
        self.processes.append(proc)
        return proc

    def stop_all(self) -> None:
        # Reverse order: the last started usually depends on the first.
        for proc in reversed(self.processes):
            proc.stop()

    def report(self, lines: int = 60) -> Iterable[tuple[str, str]]:
        for proc in self.processes:
            yield (f"process {proc.name}",
                   proc.describe() + "\n" + proc.tail(lines) + child_logs(proc.cmd, lines))


def child_logs(cmd: Sequence[str], lines: int = 60) -> str:
    """The ends of the logs a launcher's nodes wrote (`--log-dir DIR`, one
    `NAME.log` a node): a node that hangs shows as one that logged nothing,
    which the launcher's own output does not tell. Empty for other commands."""
    if "--log-dir" not in cmd:
        return ""
    i = list(cmd).index("--log-dir")
    if i + 1 >= len(cmd):
        return ""
    parts = []
    for log in sorted(Path(cmd[i + 1]).glob("*.log")):
        text = log.read_text(errors="replace").splitlines()
        body = "\n".join(text[-lines:]) if text else "(nothing logged)"
        parts.append(f"--- {log.name} (last {lines} lines) ---\n{body}")
    return "".join("\n" + p for p in parts)


# --- rclpy -------------------------------------------------------------------------


class Ros:
    """One rclpy context (on the test's domain id), its nodes and an executor.

    - `node`: the test's node; `create_node(name)` adds more (each is its own
      DDS endpoint set, as separate processes would have, but shares the
      participant of the context).
    - `spin(seconds)`, `wait_for(predicate, timeout)`: run callbacks while waiting.
    - `subscribe(type, topic)`: a list that fills with received messages.
    - `wait_for_subscribers/publishers(topic, n, timeout)`: wait for endpoint
      matching. A message published before its subscriber has matched is lost
      (volatile QoS), so wait for a match before the first publish.
    """

    def __init__(self, domain_id: int, node_name: str):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.domain_id = domain_id
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.nodes = []
        self.node = self.create_node(node_name)

    def create_node(self, name: str, **kwargs):
        import rclpy

        node = rclpy.create_node(name, context=self.context, **kwargs)
        self.executor.add_node(node)
        self.nodes.append(node)
        return node

    def spin(self, seconds: float = 0.1) -> None:
        """Run callbacks for `seconds`."""
        end = time.monotonic() + seconds
        while True:
            left = end - time.monotonic()
            if left <= 0:
                break
            self.executor.spin_once(timeout_sec=min(left, 0.05))

    def wait_for(self, predicate: Callable[[], Any], timeout: float = 10.0, **kwargs):
        """`harness.wait_for` that spins this executor between polls."""
        return wait_for(predicate, timeout, spin=self.spin, **kwargs)

    def subscribe(self, msg_type, topic: str, qos=10, node=None) -> list:
        """Subscribe; return the list that received messages are appended to."""
        received: list = []
        (node or self.node).create_subscription(msg_type, topic, received.append, qos)
        return received

    def publisher(self, msg_type, topic: str, qos=10, node=None):
        return (node or self.node).create_publisher(msg_type, topic, qos)

    def _resolve(self, topic: str, node=None) -> str:
        return (node or self.node).resolve_topic_name(topic)

    def wait_for_subscribers(self, topic: str, n: int = 1, timeout: float = 10.0, node=None) -> int:
        """Wait until the graph shows at least `n` subscriptions of `topic`
        (relative names resolve in the test node's namespace)."""
        name = self._resolve(topic, node)
        self.wait_for(lambda: self.node.count_subscribers(name) >= n,
                      timeout, what=f"{n} subscriber(s) on {name}")
        return self.node.count_subscribers(name)

    def wait_for_publishers(self, topic: str, n: int = 1, timeout: float = 10.0, node=None) -> int:
        """Wait until the graph shows at least `n` publishers of `topic`."""
        name = self._resolve(topic, node)
        self.wait_for(lambda: self.node.count_publishers(name) >= n,
                      timeout, what=f"{n} publisher(s) on {name}")
        return self.node.count_publishers(name)

    def wait_for_match(self, endpoint, n: int = 1, timeout: float = 10.0) -> int:
        """Wait until a publisher has `n` matched subscriptions (or a
        subscription `n` matched publishers): a real DDS match, stronger than
        the graph counts above."""
        if hasattr(endpoint, "get_subscription_count"):
            count, what = endpoint.get_subscription_count, "subscription(s) matched"
        else:
            count, what = endpoint.get_publisher_count, "publisher(s) matched"
        try:
            self.wait_for(lambda: count() >= n, timeout,
                          what=f"{n} {what} on {endpoint.topic_name}")
        except WaitTimeout as e:
            # what DDS had matched and what the graph shows, for the record
            topic = endpoint.topic_name
            if hasattr(endpoint, "get_subscription_count"):
                others = self.node.get_subscriptions_info_by_topic(topic)
            else:
                others = self.node.get_publishers_info_by_topic(topic)
            seen = ", ".join(f"{i.node_name} ({i.qos_profile.durability.name.lower()})"
                             for i in others) or "none"
            nodes = ", ".join(sorted(n for n, _ in self.node.get_node_names_and_namespaces()))
            raise WaitTimeout(f"{e}; matched {count()}; the graph's other side: {seen}; "
                              f"the graph's nodes: {nodes}") from None
        return count()

    def wait_for_node(self, name: str, namespace: str = "/", timeout: float = 10.0) -> bool:
        return self.wait_for(
            lambda: (name, namespace) in self.node.get_node_names_and_namespaces(),
            timeout, what=f"node {namespace.rstrip('/')}/{name}")

    def shutdown(self) -> None:
        for node in self.nodes:
            try:
                self.executor.remove_node(node)
                node.destroy_node()
            except Exception:  # noqa: BLE001 - teardown must go on
                pass
        self.executor.shutdown(timeout_sec=1.0)
        self.context.try_shutdown()


# --- the project's binaries ----------------------------------------------------------

NODE_BINARIES = ("plant_node", "allocator_node", "stabilizer_node", "multirotor_launch")


def find_binaries(names: Sequence[str] = NODE_BINARIES) -> tuple[Path | None, str]:
    """The cargo output folder (release or debug) holding every one of
    `names`, the most recently built if both do; `MULTIROTOR_BIN_DIR`
    overrides, `CARGO_TARGET_DIR` moves target/. Returns (folder or None,
    what was looked at)."""
    if os.environ.get("MULTIROTOR_BIN_DIR"):
        candidates = [Path(os.environ["MULTIROTOR_BIN_DIR"])]
    else:
        target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
        candidates = [target / "release", target / "debug"]
    found = []
    for d in candidates:
        paths = [d / n for n in names]
        if all(p.is_file() and os.access(p, os.X_OK) for p in paths):
            found.append((min(p.stat().st_mtime for p in paths), d))
    looked = ", ".join(str(d) for d in candidates)
    if not found:
        return None, looked
    return max(found)[1], looked
