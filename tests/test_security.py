"""SROS2 security (issue 27, docs/security.md): a keystore made by
`multirotor_launch security create-keystore`, the default lockstep flight with
ROS_SECURITY_* set, an unsecured rclpy intruder beside it, and what Enforce and
Permissive do without an enclave."""

from __future__ import annotations

import json
import re
import subprocess

import pytest

# what differs between two flights that are otherwise the same: the wall time,
# the log folder, and the count of states the launcher heard, which includes
# the plant's lockstep republications while it waits for its first command
# (one per `lockstep_timeout` of wall time: a slower start, such as the
# secured handshakes, hears more)
WALL_FIELDS = ("wall_seconds", "logs", "states")


def secure_env(keystore, strategy="Enforce", **extra):
    env = {"ROS_SECURITY_ENABLE": "true", "ROS_SECURITY_STRATEGY": strategy,
           "ROS_SECURITY_KEYSTORE": str(keystore)}
    env.update(extra)
    return env


def fly(launch, bins, tmp_path, name, env=None, ros=None):
    """The default lockstep flight's JSON summary without its wall-clock
    fields, and its exit code; spins `ros` meanwhile if given."""
    p = launch([bins / "multirotor_launch", "--json", "--log-dir", tmp_path / name],
               name=name, env=env)
    if ros is None:
        rc = p.wait(120)
    else:
        ros.wait_for(lambda: p.returncode is not None, timeout=120)
        rc = p.returncode
    out = p.stdout().strip().splitlines()
    assert out, f"no summary:\n{p.tail()}"
    s = json.loads(out[-1])
    # every control step's state at least (3 s of 1 ms steps and the first)
    assert s["states"] >= 3001 or rc != 0, s
    return rc, {k: v for k, v in s.items() if k not in WALL_FIELDS}


def test_keystore_layout(keystore):
    """SROS2's layout: the CAs under public/ and private/, the signed
    governance, and per enclave the six files rmw reads (S/MIME signed)."""
    for f in ("public/identity_ca.cert.pem", "public/permissions_ca.cert.pem",
              "private/identity_ca.key.pem", "private/permissions_ca.key.pem",
              "enclaves/governance.p7s", "enclaves/governance.xml"):
        assert (keystore / f).is_file(), f
    for e in ("plant_node", "allocator_node", "stabilizer_node", "detector_node", "bag_record",
              "bag_play", "multirotor_launch", "loop_bench", "multirotor_foxglove", "operator"):
        for f in ("cert.pem", "key.pem", "identity_ca.cert.pem", "permissions_ca.cert.pem",
                  "governance.p7s", "permissions.p7s"):
            assert (keystore / "enclaves" / e / f).is_file(), (e, f)
        p7s = (keystore / "enclaves" / e / "permissions.p7s").read_text()
        assert "multipart/signed" in p7s and "application/x-pkcs7-signature" in p7s, e
        assert f"<subject_name>CN=/{e}</subject_name>" in p7s, e
    gov = (keystore / "enclaves" / "governance.xml").read_text()
    assert "<allow_unauthenticated_participants>false<" in gov
    assert "<enable_join_access_control>true<" in gov
    # user data encrypted with its submessage (metadata); see docs/security.md
    # for why not also the payload on its own
    assert "<metadata_protection_kind>ENCRYPT<" in gov


def test_enforce_without_an_enclave_refuses_and_permissive_warns(launch, bins, keystore):
    """Enforce: the node refuses to start and names the missing file.
    Permissive: it runs unsecured and says so."""
    env = secure_env(keystore, ROS_SECURITY_ENCLAVE_OVERRIDE="/nobody")
    p = launch([bins / "plant_node", "--ros-args", "-p", "mode:=lockstep"], name="enforce", env=env)
    assert p.wait(30) != 0
    err = p.stderr()
    assert "refusing to start unsecured" in err, err
    assert "enclaves/nobody/cert.pem is missing" in err, err
    env = secure_env(keystore, "Permissive", ROS_SECURITY_ENCLAVE_OVERRIDE="/nobody")
    p = launch([bins / "plant_node", "--ros-args", "-p", "mode:=lockstep"], name="permissive",
               env=env)
    p.wait_for_output("running UNSECURED", timeout=20, stream="stderr")
    p.assert_alive()


def test_secured_flight_same_summary_and_the_intruder_is_shut_out(launch, bins, tmp_path,
                                                                  keystore, ros):
    """The default lockstep flight secured prints the unsecured flight's summary
    (wall-clock fields aside). An rclpy participant without security on the same
    domain, subscribed to `state` and `allocation` and publishing `fault_set`
    (motors 1, 2, 3) every 20 ms throughout, receives nothing and changes
    nothing: the final state is the unsecured flight's to the last bit. The
    control: unsecured, the same intruder reads the allocation and the
    allocator takes its fault set."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from multirotor_msgs.msg import Allocation, FaultSet, MultirotorState

    rc0, plain = fly(launch, bins, tmp_path, "plain")
    assert rc0 == 0 and plain["held"] is True, plain

    states = ros.subscribe(MultirotorState, "state")
    allocations = ros.subscribe(Allocation, "allocation")
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    pub = ros.node.create_publisher(FaultSet, "fault_set", latched)
    timer = ros.node.create_timer(0.02, lambda: pub.publish(FaultSet(failed_motors=[1, 2, 3])))
    rc, s = fly(launch, bins, tmp_path, "secured", secure_env(keystore), ros)
    assert rc == 0, s
    assert s == plain
    assert states == [], f"the intruder received {len(states)} states"
    assert allocations == [], f"the intruder received {len(allocations)} allocations"

    # the control: unsecured, the intruder reads the allocation, which is
    # made for its fault set (the launcher's flight cannot survive that:
    # stopped as soon as it is seen; whether the plant publishes a state
    # before the infeasible allocation stops it is a race)
    p = launch([bins / "multirotor_launch", "--json", "--log-dir", tmp_path / "control"],
               name="control")
    ros.wait_for(lambda: any(list(a.failed_motors) == [1, 2, 3] for a in allocations), timeout=30)
    ros.node.destroy_timer(timer)
    p.stop()


def test_create_permission_and_the_recorder_skips_what_it_may_not_read(launch, bins, keystore,
                                                                      tmp_path):
    """`create-enclave` + `create-permission` with a policy file give an enclave
    of our own a grant: the plant runs under it with `state` remapped to
    `extra_state`. `bag record -a` (its own enclave, which may read the node
    set's topics only) skips that topic with the refusal and records on."""
    policy = tmp_path / "extra.policy.xml"
    policy.write_text("""<policy version="0.2.0"><enclaves><enclave path="/extra">
      <profiles><profile ns="/" node="plant_node">
        <topics publish="ALLOW" subscribe="ALLOW"><topic>*</topic></topics>
        <services reply="ALLOW"><service>*</service></services>
      </profile></profiles></enclave></enclaves></policy>""")
    for cmd in (["create-enclave", keystore, "/extra"],
                ["create-permission", keystore, "/extra", policy]):
        out = subprocess.run([bins / "multirotor_launch", "security", *cmd],
                             capture_output=True, text=True, timeout=60)
        assert out.returncode == 0, out.stderr
    p7s = (keystore / "enclaves" / "extra" / "permissions.p7s").read_text()
    assert "<topic>rt/*</topic>" in p7s
    rec = launch([bins / "bag", "record", "-a", "--duration", "10", "-o", tmp_path / "extra.mcap"],
                 name="record", env=secure_env(keystore))
    plant = launch([bins / "plant_node", "--ros-args", "-p", "mode:=lockstep",
                    "-r", "state:=extra_state"], name="plant",
                   env=secure_env(keystore, ROS_SECURITY_ENCLAVE_OVERRIDE="/extra"))
    rec.wait_for_output(r"skipping /extra_state: .*[Nn]ot allowed by security", timeout=30,
                        stream="stderr")
    plant.assert_alive()
    rec.assert_alive()
    # and it records the plant's latched topics meanwhile (its summary at the end)
    assert rec.wait(30) == 0, rec.stderr()
    assert re.search(r"/robot_description\s+1 ", rec.stderr()), rec.stderr()


# --- certificates out of their dates, foreign certificates, tampered
# permissions (issue 27, item 5; the rustdds patch's "Certificates that
# expire" in third_party/README.md)

PANIC = "panicked"


def security_tool(bins, *args):
    out = subprocess.run([bins / "multirotor_launch", "security", *map(str, args)],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    return out


def utc(dt):
    return dt.strftime("%Y-%m-%dT%H:%M:%SZ")


def refused_at_start(launch, bins, name, env, *expected):
    """A plant under Enforce that must stop at participant creation with an
    error (not a panic) whose text holds each of `expected`."""
    p = launch([bins / "plant_node", "--ros-args", "-p", "mode:=lockstep"], name=name, env=env)
    rc = p.wait(30)
    err = p.stderr()
    assert rc not in (0, None), f"{name}: exit {rc}\n{err}"
    assert PANIC not in err, err
    assert "Not allowed by security" in err, err
    for e in expected:
        assert e in err, f"{name}: {e!r} not in\n{err}"
    return err


def copy_enclave(src_keystore, dst_keystore, enclave):
    import shutil
    shutil.copytree(src_keystore / "enclaves" / enclave, dst_keystore / "enclaves" / enclave)
    return dst_keystore / "enclaves" / enclave


def test_certificates_out_of_their_dates_are_refused_at_start(launch, bins, keystore, tmp_path):
    """Our own identity certificate, expired or not yet valid, and an expired
    identity or permissions CA: the participant is not created, the node
    exits under Enforce with the file, the subject and both dates (the
    certificates' signatures are all good: only the dates are wrong)."""
    import datetime
    security_tool(bins, "create-enclave", keystore, "/expired",
                  "--not-before", "2020-01-01T00:00:00Z", "--not-after", "2021-01-01T00:00:00Z")
    soon = datetime.datetime.now(datetime.timezone.utc) + datetime.timedelta(days=30)
    security_tool(bins, "create-enclave", keystore, "/early", "--not-before", utc(soon))
    refused_at_start(launch, bins, "expired",
                     secure_env(keystore, ROS_SECURITY_ENCLAVE_OVERRIDE="/expired"),
                     "My own identity certificate", "enclaves/expired/cert.pem is refused",
                     "certificate 'CN=/expired' has expired: valid from 2020-01-01T00:00:00Z "
                     "to 2021-01-01T00:00:00Z, now ")
    refused_at_start(launch, bins, "early",
                     secure_env(keystore, ROS_SECURITY_ENCLAVE_OVERRIDE="/early"),
                     "enclaves/early/cert.pem is refused",
                     f"certificate 'CN=/early' is not valid yet: valid from {utc(soon)}")

    # CAs that expired: a keystore made with them (its enclaves' own
    # certificates are within their dates)
    old = tmp_path / "old_cas"
    security_tool(bins, "create-keystore", old,
                  "--not-before", "2019-01-01T00:00:00Z", "--not-after", "2020-01-01T00:00:00Z")
    refused_at_start(launch, bins, "old_identity_ca", secure_env(old),
                     "My identity CA certificate", "enclaves/plant_node/identity_ca.cert.pem is "
                     "refused: certificate 'CN=multirotor identity_ca' has expired: valid from "
                     "2019-01-01T00:00:00Z to 2020-01-01T00:00:00Z")
    # the identity of the good keystore, the permissions of the old one
    mixed = tmp_path / "mixed"
    edir = copy_enclave(keystore, mixed, "plant_node")
    for f in ("permissions_ca.cert.pem", "governance.p7s", "permissions.p7s"):
        (edir / f).write_bytes((old / "enclaves" / "plant_node" / f).read_bytes())
    refused_at_start(launch, bins, "old_permissions_ca", secure_env(mixed),
                     "Validating local permissions failed",
                     "enclaves/plant_node/permissions_ca.cert.pem is refused: certificate "
                     "'CN=multirotor permissions_ca' has expired")


def test_a_tampered_permissions_document_or_a_foreign_certificate_is_refused_at_start(
        launch, bins, keystore, tmp_path):
    """A permissions.p7s whose signed text was changed (one grant widened),
    and an identity certificate and key of another keystore beside this
    keystore's CA: refused at participant creation, the node exits."""
    tampered = tmp_path / "tampered"
    edir = copy_enclave(keystore, tampered, "plant_node")
    p7s = (edir / "permissions.p7s").read_text()
    assert p7s.count("<topic>rt/state</topic>") == 1
    (edir / "permissions.p7s").write_text(p7s.replace("<topic>rt/state</topic>",
                                                      "<topic>rt/*</topic>"))
    err = refused_at_start(launch, bins, "tampered", secure_env(tampered),
                           "Validating local permissions failed")
    assert re.search(r"[Ss]ignature|[Dd]igest", err), err

    other = tmp_path / "other"
    security_tool(bins, "create-keystore", other)
    foreign = tmp_path / "foreign"
    edir = copy_enclave(keystore, foreign, "plant_node")
    for f in ("cert.pem", "key.pem"):
        (edir / f).write_bytes((other / "enclaves" / "plant_node" / f).read_bytes())
    refused_at_start(launch, bins, "foreign", secure_env(foreign),
                     "My own identity certificate does not verify against identity CA: file:",
                     "enclaves/plant_node/cert.pem ('CN=/plant_node') is not signed by file:",
                     "enclaves/plant_node/identity_ca.cert.pem ('CN=multirotor identity_ca')")


def test_remote_participants_with_a_foreign_or_expired_certificate_are_not_matched(
        launch, bins, keystore, tmp_path):
    """Beside a good plant (this keystore) run a plant of another keystore
    (its own CAs: a certificate our identity CA did not sign) and a plant
    whose certificate expired after it started (created 5 s before it
    expires). After the expiry the good plant refuses both in the handshake,
    its log naming each certificate and why; a recorder of this keystore
    started then records the good plant's topics and none of the other two
    (namespaced, so any match would show); every process keeps running."""
    import datetime
    import time
    policy = tmp_path / "any.policy.xml"
    policy.write_text("""<policy version="0.2.0"><enclaves>""" + "".join(
        f"""<enclave path="/{e}"><profiles><profile ns="/" node="plant_node">
          <topics publish="ALLOW" subscribe="ALLOW"><topic>*</topic></topics>
          <services reply="ALLOW"><service>*</service></services>
        </profile></profiles></enclave>""" for e in ("expiring", "extra")) +
        "</enclaves></policy>")
    other = tmp_path / "other"
    security_tool(bins, "create-keystore", other)
    security_tool(bins, "create-enclave", other, "/extra")
    security_tool(bins, "create-permission", other, "/extra", policy)
    security_tool(bins, "create-enclave", keystore, "/probe")  # may read every topic
    ends = datetime.datetime.now(datetime.timezone.utc) + datetime.timedelta(seconds=5)
    security_tool(bins, "create-enclave", keystore, "/expiring", "--not-after", utc(ends))
    security_tool(bins, "create-permission", keystore, "/expiring", policy)
    # RustDDS's warnings and errors in each plant's log (the refusals, and
    # what went on if a test fails)
    plant = [bins / "plant_node", "--ros-args", "-p", "mode:=lockstep", "--log-level", "warn",
             "--enable-external-lib-logs"]
    expiring = launch(plant + ["-r", "__ns:=/expiring"], name="expiring",
                      env=secure_env(keystore, ROS_SECURITY_ENCLAVE_OVERRIDE="/expiring"))
    # wait for it to expire (a second more: the dates have whole seconds)
    time.sleep(max(0.0, (ends - datetime.datetime.now(datetime.timezone.utc)).total_seconds())
               + 1.0)
    expiring.assert_alive()

    good = launch(plant, name="good",
                  env=secure_env(keystore))
    wrong = launch(plant + ["-r", "__ns:=/wrong"], name="wrong",
                   env=secure_env(other, ROS_SECURITY_ENCLAVE_OVERRIDE="/extra"))
    # the good plant refuses both in the handshake (as the initiator or the
    # replier, whichever it is)
    good.wait_for_output("Remote identity certificate refused: certificate 'CN=/expiring' has "
                         f"expired: valid from .* to {utc(ends)}, now ", timeout=20,
                         stream="stderr")
    good.wait_for_output("Remote identity certificate 'CN=/extra' refused: not signed by my "
                         "identity CA 'CN=multirotor identity_ca'", timeout=20, stream="stderr")
    # the recorder starts once the good plant is up: two participants that
    # start in the same instant may miss each other's first announcements
    # and meet only at the next, 10 s later (third_party/README.md,
    # "Discovery that completes")
    rec = launch([bins / "bag", "record", "-a", "--duration", "16", "-o", tmp_path / "r.mcap"],
                 name="record", env=secure_env(keystore, ROS_SECURITY_ENCLAVE_OVERRIDE="/probe"))
    assert rec.wait(50) == 0, rec.stderr()
    rerr = rec.stderr()
    # the good plant was matched and recorded, the other two never seen
    assert re.search(r"/robot_description\s+1 ", rerr), rerr
    assert "/wrong/" not in rerr and "/expiring/" not in rerr, rerr
    for p in (good, wrong, expiring):
        p.assert_alive()
    for p in (good, wrong, expiring):
        assert PANIC not in p.stderr(), p.stderr()
