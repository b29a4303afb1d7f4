"""The Python half of scripts/colcon_check.sh (see there). Subcommands:

  packages           from `cargo metadata` (stdin): one line per ROS 2 Rust
                     package, "NAME EXE...", after checking that every
                     workspace member with executables is one (package.xml,
                     ament_cmake, CMakeLists.txt installing exactly its
                     executables), except the libraries and tools kept out of
                     colcon (NOT_ROS)
  listed WS NAMES..  `colcon list` (stdin) names exactly NAMES, each where it
                     should be, with the right build type
  blocklist          the COLCON_EXTENSION_BLOCKLIST value that leaves out every
                     extension of colcon-cargo and colcon-ros-cargo
  index WS SPEC      in the shell of WS/install/setup.sh: every package in the
                     ament index at its own install prefix, each executable
                     where `ros2 run` looks, rclpy imports multirotor_msgs from
                     the colcon install, the installed binaries are the ones of
                     the shared cargo target directory
  smoke WS SPEC      inside scripts/netns: the three installed nodes over DDS,
                     seen from rclpy, then the installed launcher

SPEC is the output of `packages` (one "NAME EXE..." per line) in a file.
"""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MSGS = "multirotor_msgs"
# Workspace members that are no ROS 2 package: libraries and development tools.
NOT_ROS = {
    "multirotor_model", "multirotor_thesis", "multirotor_control", "multirotor_sim",
    "multirotor_detection", "multirotor_ros", "multirotor_cli", "multirotor_procs",
    "loop_bench", "multirotor_fuzz",
}

passed: list[str] = []


def ok(what: str) -> None:
    passed.append(what)
    print(f"colcon_check: ok: {what}", flush=True)


def fail(what: str) -> None:
    print(f"colcon_check: FAILED: {what}", file=sys.stderr, flush=True)
    print(f"colcon_check: {len(passed)} passed, 1 failed", flush=True)
    sys.exit(1)


def read_spec(path: str) -> dict[str, list[str]]:
    spec = {}
    for line in Path(path).read_text().splitlines():
        name, *exes = line.split()
        spec[name] = exes
    return spec


def package_xml(folder: Path) -> tuple[str, str] | None:
    """(name, build type) of folder/package.xml, or None without one."""
    path = folder / "package.xml"
    if not path.is_file():
        return None
    root = ET.parse(path).getroot()
    name = (root.findtext("name") or "").strip()
    build_type = (root.findtext("export/build_type") or "").strip()
    return name, build_type


def cmd_packages() -> None:
    meta = json.load(sys.stdin)
    members = set(meta["workspace_members"])
    out = []
    for pkg in sorted(meta["packages"], key=lambda p: p["name"]):
        if pkg["id"] not in members:
            continue
        folder = Path(pkg["manifest_path"]).parent
        exes = sorted(t["name"] for t in pkg["targets"] if "bin" in t["kind"])
        xml = package_xml(folder)
        if pkg["name"] == MSGS:
            if xml != (MSGS, "ament_cmake"):
                fail(f"{folder}/package.xml must stay the ament_cmake package {MSGS}, is {xml}")
            continue
        if pkg["name"] in NOT_ROS:
            if xml is not None:
                fail(f"{pkg['name']} is kept out of colcon but has {folder}/package.xml")
            continue
        if xml is None:
            fail(f"workspace member {pkg['name']} ({folder}) has executables {exes} but no "
                 "package.xml: colcon would not build it (add package.xml and CMakeLists.txt as the other "
                 "Rust packages have them, or list it in NOT_ROS of scripts/colcon_check.py)")
        name, build_type = xml
        if build_type != "ament_cmake":
            fail(f"{folder}/package.xml: build type {build_type!r}, expected ament_cmake "
                 "(CMakeLists.txt calling multirotor_cargo_package, docs/colcon.md)")
        if name != pkg["name"]:
            fail(f"{folder}: package.xml names {name!r} but Cargo.toml {pkg['name']!r}")
        installed = cmake_executables(folder)
        if installed != exes:
            fail(f"{folder}/CMakeLists.txt installs {installed}, but the crate's executables "
                 f"are {exes}: list them in multirotor_cargo_package(EXECUTABLES ...)")
        if not exes:
            fail(f"{name}: a ROS 2 package without an executable")
        out.append(f"{name} {' '.join(exes)}")
    if not out:
        fail("no Rust ROS 2 package in the workspace")
    print("\n".join(out))


def cmake_executables(folder: Path) -> list[str]:
    """The EXECUTABLES of folder/CMakeLists.txt's multirotor_cargo_package call."""
    path = folder / "CMakeLists.txt"
    text = path.read_text() if path.is_file() else ""
    calls = re.findall(r"^\s*multirotor_cargo_package\(\s*EXECUTABLES([^)]*)\)", text, re.M)
    if len(calls) != 1:
        fail(f"{path}: expected one multirotor_cargo_package(EXECUTABLES ...), found {len(calls)}")
    return sorted(calls[0].split())


def cmd_blocklist() -> None:
    from importlib.metadata import PackageNotFoundError, distribution

    names = []
    for dist in ("colcon-cargo", "colcon-ros-cargo"):
        try:
            eps = distribution(dist).entry_points
        except PackageNotFoundError:
            continue
        names += [f"{ep.group}.{ep.name}" for ep in eps if ep.group.startswith("colcon")]
    print(":".join(sorted(names)))


def cmd_listed(ws: str, names: list[str]) -> None:
    """stdin: `colcon list` (name, path, type per line)."""
    found = {}
    for line in sys.stdin.read().splitlines():
        parts = line.split("\t")
        if len(parts) != 3:
            fail(f"unexpected `colcon list` line: {line!r}")
        found[parts[0]] = (Path(parts[1]), parts[2].strip("()"))
    if set(found) != set(names):
        fail(f"colcon sees {sorted(found)}; expected exactly {sorted(names)} "
             f"(extra: {sorted(set(found) - set(names))}, missing: {sorted(set(names) - set(found))})")
    for name, (path, kind) in found.items():
        want = "ros.ament_cmake"
        if kind != want:
            fail(f"colcon identifies {name} as {kind}, expected {want}")
        if (Path(ws) / path).resolve().parent != ROOT:
            fail(f"colcon found {name} at {path}, not in a top-level folder of the repository")
    ok(f"colcon list: exactly {len(names)} packages ({', '.join(sorted(names))}), "
       "none of " + ", ".join(sorted(NOT_ROS)) + " nor the workspace root")


def cmd_index(ws: str, spec_path: str) -> None:
    from ament_index_python.packages import get_packages_with_prefixes
    from ament_index_python.resources import get_resource, has_resource

    install = Path(ws).resolve() / "install"
    spec = read_spec(spec_path)
    prefixes = get_packages_with_prefixes()
    for name in [MSGS, *spec]:
        prefix = prefixes.get(name)
        if prefix is None:
            fail(f"{name} is not in the ament index (AMENT_PREFIX_PATH={os.environ.get('AMENT_PREFIX_PATH')})")
        if Path(prefix).resolve() != install / name:
            fail(f"{name} found at {prefix}, expected the colcon install {install / name}")
        if not (Path(prefix) / "share" / name / "package.xml").is_file():
            fail(f"{name}: no share/{name}/package.xml in {prefix}")
    ok(f"ament index: {len(spec) + 1} packages, each at install/<pkg>")

    # `ros2 interface show multirotor_msgs/msg/...` reads this resource
    content, _ = get_resource("rosidl_interfaces", MSGS)
    interfaces = set(content.split())
    for t in ("FaultSet", "FlightState", "Allocation", "MotorSpeeds", "MultirotorState",
              "StabilizerStatus", "DetectorStatus"):
        if f"msg/{t}.msg" not in interfaces:
            fail(f"rosidl_interfaces of {MSGS} lacks msg/{t}.msg: {sorted(interfaces)}")
    for name in spec:
        if has_resource("rust_packages", name):
            fail(f"{name} is registered as a rust_package: colcon-ros-cargo would patch its "
                 "installed copy into every cargo build of the workspace (docs/colcon.md)")
    if has_resource("rust_packages", MSGS):
        fail(f"{MSGS} is registered as a rust_package: a rosidl_generator_rs in the underlay "
             "generated a second multirotor_msgs crate (see docs/colcon.md)")
    ok(f"{MSGS}: rosidl_interfaces lists the 6 messages; no generated second Rust crate; "
       "no package registered as a rust_package")

    # what `ros2 run PKG EXE` runs: PREFIX/lib/PKG/EXE, executable; and
    # `ros2 pkg executables PKG` lists exactly the files there
    for name, exes in spec.items():
        lib = install / name / "lib" / name
        there = sorted(p.name for p in lib.iterdir() if p.is_file() and os.access(p, os.X_OK)) \
            if lib.is_dir() else []
        if there != sorted(exes):
            fail(f"{lib}: executables {there}, expected {sorted(exes)}")
        for exe in exes:
            built = ROOT / "target" / "debug" / exe
            if not built.is_file() or built.read_bytes() != (lib / exe).read_bytes():
                fail(f"{lib / exe} is not the binary of the shared target directory ({built})")
    ok("executables at install/<pkg>/lib/<pkg>/<exe>, identical to target/debug's: "
       + ", ".join(f"{n}/{e}" for n, es in spec.items() for e in es))

    import rclpy  # noqa: F401  (the wheels' rclpy, with the colcon install on top)
    import multirotor_msgs.msg as m

    if not Path(m.__file__).resolve().is_relative_to(install / MSGS):
        fail(f"multirotor_msgs imported from {m.__file__}, not from {install / MSGS}")
    a = m.Allocation(failed_motors=[1], fault_type=m.Allocation.TYPE_I)
    if list(a.failed_motors) != [1] or m.Allocation.INFEASIBLE != 3:
        fail("multirotor_msgs.msg.Allocation does not behave")
    ok(f"rclpy imports multirotor_msgs from {install / MSGS}")

    exe = install / "plant_node" / "lib" / "plant_node" / "plant_node"
    args = ["simulate", "--frame", "hexa", "--failed", "1", "--stabilize", "--dtheta0", "0.05",
            "--duration", "1", "--json"]
    run = subprocess.run([str(exe), *args], capture_output=True, text=True, timeout=120)
    if run.returncode != 0:
        fail(f"{exe} {' '.join(args)}: exit {run.returncode}: {run.stderr.strip()}")
    out = json.loads(run.stdout)
    final = out["final"]
    # hexa, motor 1 failed: type I (the failed motor turns at exactly 0; hover
    # holds its opposite, motor 4, at u = 0, so with the default physical
    # model's feedback, position hold flying it back, it turns at most a few
    # percent of the others' speed; the other four carry the weight); the
    # stabilized hexa takes the 0.05 rad pitch offset back
    rpm = final["rpm"]
    carrying = [r for i, r in enumerate(rpm) if i not in (0, 3)]
    if out.get("fault_type") != "I" or rpm[0] != 0.0 \
            or not 0.0 <= rpm[3] < 0.05 * min(carrying) or not all(r > 0 for r in carrying):
        fail(f"simulate: fault type {out.get('fault_type')}, final rpm {rpm}")
    if not (out["max_attitude_deviation"] >= 0.05 and abs(final["theta"]) < 0.01
            and all(math.isfinite(final[k]) for k in ("psi", "theta", "phi"))):
        fail(f"simulate: the hexa did not take the offset back: {out}")
    ok(f"installed plant_node simulate --json: {out['steps']} steps, theta 0.05 -> "
       f"{final['theta']:.2e} rad")
    print(f"colcon_check: {len(passed)} passed, 0 failed", flush=True)


def cmd_smoke(ws: str, spec_path: str) -> None:
    sys.path.insert(0, str(ROOT / "tests"))
    import harness
    from ament_index_python.packages import get_package_prefix

    problem = harness.network_namespace_problem()
    if problem:
        fail(f"refusing to open DDS: {problem}; run inside scripts/netns")
    spec = read_spec(spec_path)

    def exe(pkg: str, name: str) -> Path:
        """Where `ros2 run pkg name` looks."""
        return Path(get_package_prefix(pkg)) / "lib" / pkg / name

    domain = harness.next_domain_id()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               RCUTILS_LOGGING_BUFFERED_STREAM="0")
    os.environ.update(env)
    log_dir = Path(tempfile.mkdtemp(prefix="colcon_smoke_", dir=Path(ws)))
    launcher = harness.Launcher(log_dir, env=lambda: env)
    ros = None
    try:
        from multirotor_msgs.msg import Allocation, FaultSet, MultirotorState

        ros = harness.Ros(domain, "colcon_smoke")
        states = ros.subscribe(MultirotorState, "state")
        allocations = ros.subscribe(Allocation, "allocation")
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

        # like the nodes' own latched fault_set writer, so every reader matches
        faults = ros.publisher(FaultSet, "fault_set", QoSProfile(
            depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
            reliability=ReliabilityPolicy.RELIABLE))
        hexa = ["-p", "frame:=hexa"]
        launcher([exe("plant_node", "plant_node"), "--ros-args", *hexa, "-p", "mode:=realtime"])
        launcher([exe("allocator_node", "allocator_node"), "--ros-args", *hexa])
        launcher([exe("stabilizer_node", "stabilizer_node")])
        ros.wait_for(lambda: states and allocations, 60,
                     what="a state and an allocation from the installed nodes")
        if list(allocations[-1].failed_motors) != [] or allocations[-1].frame != "hexa":
            fail(f"first allocation: {allocations[-1]}")
        ok(f"installed plant_node, allocator_node, stabilizer_node: state (t = "
           f"{states[-1].header.stamp.sec + states[-1].header.stamp.nanosec * 1e-9:.3f} s) "
           "and a hexa hover allocation seen from rclpy")
        # every latched subscription is two readers (volatile and
        # transient-local, ros_common's Node::subscribe): plant and allocator
        ros.wait_for_match(faults, 4, 30)

        def applied():
            alloc = any(list(a.failed_motors) == [1] and a.fault_type == Allocation.TYPE_I
                        for a in allocations)
            return alloc and any(s.rpm[0] == 0.0 for s in states[-20:])

        # one publish must reach both (the transient-local writer keeps it
        # for a reader that matches later); if it does not, say so with what
        # DDS matched, and publish again: this check is about the installed
        # packages, the one-shot guarantee is tests/test_oneshot.py's
        faults.publish(FaultSet(failed_motors=[1]))
        publishes = 1
        try:
            ros.wait_for(applied, 10, what="the allocator and the plant to apply fault_set [1]")
        except harness.WaitTimeout:
            graph = [(i.node_name, getattr(i.qos_profile.durability, "name", "?"))
                     for i in ros.node.get_subscriptions_info_by_topic("/fault_set")]
            print(f"colcon_check: WARNING: one fault_set publish was not applied by both nodes "
                  f"within 10 s (allocator: "
                  f"{any(list(a.failed_motors) == [1] for a in allocations)}, "
                  f"plant: {any(s.rpm[0] == 0.0 for s in states[-20:])}; the writer matched "
                  f"{faults.get_subscription_count()} readers: {graph}); publishing again",
                  flush=True)

            def again():
                nonlocal publishes
                faults.publish(FaultSet(failed_motors=[1]))
                publishes += 1
                return applied()

            ros.wait_for(again, 20, what="a type I allocation for motor 1 and the plant "
                         "stopping motor 1", interval=0.5)
        ok(f"fault_set [1] from rclpy ({publishes} publish(es)): type I allocation, "
           "the plant stops motor 1")
    except harness.WaitTimeout as e:
        launcher.stop_all()
        for title, text in launcher.report():
            print(f"--- {title}\n{text}", file=sys.stderr)
        fail(str(e))
    finally:
        launcher.stop_all()
        if ros is not None:
            ros.shutdown()

    # the installed launcher finds the installed nodes through AMENT_PREFIX_PATH
    # (they are not next to it: lib/multirotor_launch/ holds only itself)
    if "multirotor_launch" in spec:
        cmd = [str(exe("multirotor_launch", "multirotor_launch")), "--json", "--duration", "1.5",
               "--log-dir", str(log_dir / "launch")]
        # and the installed Foxglove bridge beside them (any free port)
        with_bridge = "multirotor_foxglove" in spec
        if with_bridge:
            cmd += ["--foxglove", "0"]
        run = subprocess.run(cmd, capture_output=True, text=True, timeout=180, env=env)
        lines = run.stdout.strip().splitlines()
        if run.returncode != 0 or not lines:
            fail(f"{' '.join(cmd)}: exit {run.returncode}\n{run.stdout}\n{run.stderr}")
        summary = json.loads(lines[-1])
        if summary.get("held") is not True or summary.get("fault_type") != "I":
            fail(f"installed multirotor_launch: {summary}")
        ok(f"installed multirotor_launch started the installed nodes: type I, held "
           f"(largest tilt after the fault {summary['max_tilt_after_fault']:.2e} rad)")
        if with_bridge:
            logs = "".join(p.read_text(errors="replace")
                           for p in (log_dir / "launch").glob("multirotor_foxglove*"))
            port = re.search(r"multirotor_foxglove: port (\d+)", logs)
            if not port:
                fail(f"the installed multirotor_foxglove did not start: {logs[-2000:]}")
            ok(f"installed multirotor_launch --foxglove started the installed bridge (port {port.group(1)})")
    print(f"colcon_check: {len(passed)} passed, 0 failed", flush=True)


def main(argv: list[str]) -> None:
    if not argv:
        sys.exit(__doc__)
    cmd, args = argv[0], argv[1:]
    if cmd == "packages":
        cmd_packages()
    elif cmd == "listed":
        cmd_listed(args[0], args[1:])
    elif cmd == "blocklist":
        cmd_blocklist()
    elif cmd == "index":
        cmd_index(*args)
    elif cmd == "smoke":
        cmd_smoke(*args)
    else:
        sys.exit(f"unknown subcommand {cmd!r}\n{__doc__}")


if __name__ == "__main__":
    main(sys.argv[1:])
