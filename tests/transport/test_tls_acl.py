"""Who may speak, checked at a real router: ``emberline router --tls DIR`` in its own process,
and raw Zenoh sessions (not our bus, whose own checks would hide the router's) that hold one
certificate each, or none. Every wait is a bounded poll on a condition."""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
import threading
import time

import pytest

from transport.pki import KeysError, init_keys, read_manifest
from transport.router import READY_PREFIX, free_tcp_endpoint
from transport.tls import identity
from transport.zenoh_config import zenoh_config

zenoh = pytest.importorskip("zenoh")

SWARM = "acl1"
P = f"emberline/{SWARM}/"


@pytest.fixture(scope="module")
def keys(tmp_path_factory):
    d = tmp_path_factory.mktemp("keys")
    init_keys(d, 3, swarm=SWARM)
    return d


def _start_router(keys, *extra):
    endpoint = free_tcp_endpoint()
    argv = ["router", "--listen", endpoint, "--tls", str(keys), *extra]
    proc = subprocess.Popen(
        [sys.executable, "-m", "emberline", *argv],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    line = proc.stdout.readline()  # the router prints it once its session is open
    if not line.startswith(READY_PREFIX):
        proc.kill()
        pytest.fail(f"router did not start: {line!r} {proc.stderr.read()}")
    return proc, endpoint.replace("tcp/", "tls/")


def _stop(proc):
    proc.terminate()
    proc.wait(timeout=10)


@pytest.fixture(scope="module")
def router(keys):
    proc, endpoint = _start_router(keys)
    yield endpoint
    _stop(proc)


def _cfg(endpoint, tls=None, timeout_ms=1500):
    cfg = zenoh_config(mode="client", connect=[endpoint], tls=tls)
    cfg.insert_json5("connect/timeout_ms", str(timeout_ms))
    return cfg


def _session(keys, router, name):
    return zenoh.open(_cfg(router, identity(keys, name)))


class _Heard:
    def __init__(self, session, *key_exprs):
        self.samples: list[tuple[str, bytes]] = []
        self._lock = threading.Lock()
        self.subs = [session.declare_subscriber(k, self._on) for k in key_exprs]

    def _on(self, sample):
        with self._lock:
            self.samples.append((str(sample.key_expr), sample.payload.to_bytes()))

    def heard_keys(self) -> set[str]:
        with self._lock:
            return {k for k, _ in self.samples}


def _until(condition, timeout_s=10.0, step_s=0.05, each=None) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if each is not None:
            each()
        if condition():
            return True
        time.sleep(step_s)
    return condition()


def test_keys_init_writes_private_files_and_refuses_to_overwrite(keys):
    mode = stat.S_IMODE(os.stat(keys).st_mode)
    assert mode == 0o700
    names = sorted(os.listdir(keys))
    assert {"ca.pem", "ca.key", "router.pem", "agent-2.key", "ground.pem", "swarm.key"} <= set(
        names
    )
    for n in names:
        assert stat.S_IMODE(os.stat(keys / n).st_mode) == 0o600, n
    assert read_manifest(keys) | {"not_after": None} == {
        "swarm": SWARM,
        "agents": 3,
        "hosts": [],
        "not_after": None,
    }
    before = (keys / "agent-1.key").read_bytes()
    with pytest.raises(KeysError, match="already holds keys"):
        init_keys(keys, 3, swarm=SWARM)
    assert (keys / "agent-1.key").read_bytes() == before


def test_certificates_name_their_holder_and_chain_to_the_swarm_ca(keys):
    from cryptography import x509
    from cryptography.x509.oid import NameOID

    ca = x509.load_pem_x509_certificate((keys / "ca.pem").read_bytes())
    for name in ("router", "agent-0", "agent-2", "ground", "recorder"):
        cert = x509.load_pem_x509_certificate((keys / f"{name}.pem").read_bytes())
        cn = cert.subject.get_attributes_for_oid(NameOID.COMMON_NAME)[0].value
        assert cn == name
        cert.verify_directly_issued_by(ca)


def test_an_outsider_is_refused(keys, router, tmp_path):
    # no certificate at all: the TLS handshake fails, so no session opens
    bare = _cfg(router)
    bare.insert_json5("transport/link/tls/root_ca_certificate", json.dumps(str(keys / "ca.pem")))
    with pytest.raises(Exception, match=r"(?i)unable to connect|timeout"):
        zenoh.open(bare)
    # a well-formed certificate with the right name, from another CA
    init_keys(tmp_path / "other", 3, swarm=SWARM)
    with pytest.raises(Exception, match=r"(?i)unable to connect|timeout"):
        zenoh.open(_cfg(router, identity(tmp_path / "other", "agent-1")))
    # and the insider's session opens
    with _session(keys, router, "agent-1") as s:
        assert s.info.zid() is not None


def test_an_agent_publishes_only_its_own_beacon(keys, router):
    with (
        _session(keys, router, "recorder") as rec,
        _session(keys, router, "agent-2") as a2,
    ):
        heard = _Heard(rec, P + "state/*", P + "truth/**")

        def speak():
            # 10 ms apart: the router's rate cap over all state/* keys of a link (a minimum
            # interval) would otherwise drop the second of two beacons
            a2.put(P + "state/1", b"forged beacon")  # another agent's key
            a2.put(P + "truth/1", b"forged truth")
            time.sleep(0.01)
            a2.put(P + "state/2", b"own beacon")  # its own: the control
            time.sleep(0.01)

        assert _until(lambda: P + "state/2" in heard.heard_keys(), each=speak)
        assert _until(
            lambda: P + "truth/2" in heard.heard_keys(), each=lambda: a2.put(P + "truth/2", b"t")
        )
        for _ in range(20):
            speak()
        time.sleep(0.3)
        assert heard.heard_keys() == {P + "state/2", P + "truth/2"}


def test_the_ground_bridge_cannot_publish_guidance(keys, router):
    with (
        _session(keys, router, "agent-0") as a0,
        _session(keys, router, "agent-1") as a1,
        _session(keys, router, "ground") as gnd,
    ):
        heard = _Heard(a0, P + "guidance")

        def speak():
            gnd.put(P + "guidance", b"ground")
            gnd.put(P + "state/0", b"ground")
            a1.put(P + "guidance", b"agent 1")  # the control

        assert _until(lambda: (P + "guidance", b"agent 1") in heard.samples, each=speak)
        for _ in range(20):
            speak()
        time.sleep(0.3)
        assert {payload for _k, payload in heard.samples} == {b"agent 1"}


def test_the_ground_bridge_hears_the_radio_and_the_liveliness_of_agents(keys, router):
    with _session(keys, router, "ground") as gnd, _session(keys, router, "agent-1") as a1:
        heard = _Heard(gnd, P + "guidance", P + "state/*")
        alive: list[str] = []
        watch = gnd.liveliness().declare_subscriber(
            P + "alive/*", lambda s: alive.append(str(s.key_expr)), history=True
        )
        token = a1.liveliness().declare_token(P + "alive/1")
        assert _until(
            lambda: P + "state/1" in heard.heard_keys(), each=lambda: a1.put(P + "state/1", b"b")
        )
        assert _until(lambda: P + "alive/1" in alive)
        token.undeclare()
        watch.undeclare()


def test_two_sites_routers_joined_over_tls_carry_the_team_and_its_rules(keys, router):
    # a second site's router joins the first; agent 1 speaks at one site, the recorder
    # listens at the other, and agent 2's forgery at the second site is dropped there
    proc, site_b = _start_router(keys, "--connect", router)
    try:
        with (
            _session(keys, router, "recorder") as rec,
            _session(keys, site_b, "agent-1") as a1,
            _session(keys, site_b, "agent-2") as a2,
        ):
            heard = _Heard(rec, P + "state/*")

            def speak():
                a2.put(P + "state/1", b"forged")
                a1.put(P + "state/1", b"agent 1")

            assert _until(lambda: (P + "state/1", b"agent 1") in heard.samples, each=speak)
            for _ in range(20):
                speak()
            time.sleep(0.3)
            assert {payload for _k, payload in heard.samples} == {b"agent 1"}
    finally:
        _stop(proc)


def test_only_the_router_certificate_can_serve(keys):
    # an agent's key cannot pose as a router: its certificate names no host and is for
    # client authentication only, so a teammate refuses the handshake
    endpoint = free_tcp_endpoint()
    fake = zenoh.open(zenoh_config(mode="router", listen=[endpoint], tls=identity(keys, "agent-1")))
    try:
        with pytest.raises(Exception, match=r"(?i)unable to connect|timeout"):
            zenoh.open(_cfg(endpoint.replace("tcp/", "tls/"), identity(keys, "agent-2")))
    finally:
        fake.close()


def test_router_refuses_options_the_keys_contradict(keys, capsys):
    from emberline.cli import main

    assert main(["router", "--listen", "tcp/127.0.0.1:1", "--tls", str(keys), "--agents", "5"]) == 2
    assert "for 3 agents" in capsys.readouterr().err
    assert main(["router", "--listen", "tcp/127.0.0.1:1", "--no-truth"]) == 2
    assert "needs --tls" in capsys.readouterr().err


def test_keys_init_refuses_bad_input_before_writing_anything(tmp_path):
    for kwargs, match in (
        ({"valid_days": 10**8}, "--days"),
        ({"hosts": ["héllo"]}, "--host"),
        ({"hosts": [""]}, "--host"),
    ):
        d = tmp_path / f"k{len(match)}{len(str(kwargs))}"
        with pytest.raises(KeysError, match=match):
            init_keys(d, 2, **kwargs)
        assert not d.exists()
    (tmp_path / "file").write_text("x")
    with pytest.raises(KeysError, match="is a file"):
        init_keys(tmp_path / "file", 2)
    shared = tmp_path / "shared"
    shared.mkdir(mode=0o755)
    shared.chmod(0o755)
    with pytest.raises(KeysError, match="open to other users"):
        init_keys(shared, 2)
