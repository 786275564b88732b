"""The swarm's keys: a CA, one certificate per identity, the HMAC secret (``emberline keys init``).

A key directory holds, every file mode ``0600`` in a ``0700`` directory:

=====================  ===================================================================
``ca.pem``, ``ca.key``  the swarm CA (self-signed, EC P-256). Keep ``ca.key`` offline once
                        the team's certificates are issued: nothing at run time reads it.
``router.pem/.key``     the routers' certificate (CN ``router``; SANs ``localhost``,
                        ``127.0.0.1`` and every ``--host``)
``agent-K.pem/.key``    one per agent id K (CN ``agent-K``)
``ground.pem/.key``     the ground bridge (CN ``ground``)
``recorder.pem/.key``   a mission launcher's recorder (CN ``recorder``: truth and radio,
                        subscribe only)
``swarm.key``           the swarm's HMAC secret, 32 random bytes as hex (``--key-file``)
``swarm.json``          what was issued: swarm name, team size, hosts
=====================  ===================================================================

Only the router certificate can serve a TLS link (server authentication, with the routers'
names); it also authenticates a router to the routers it joins. The others authenticate
clients only, so an agent's or the bridge's key cannot pose as a router. The access-control
rules key on the common name (``transport.acl``).
"""

from __future__ import annotations

import contextlib
import datetime as dt
import ipaddress
import json
import os
import secrets
from collections.abc import Sequence
from pathlib import Path

__all__ = [
    "GROUND",
    "RECORDER",
    "ROUTER",
    "KeysError",
    "agent_name",
    "init_keys",
    "read_manifest",
]

ROUTER = "router"
GROUND = "ground"
RECORDER = "recorder"
MANIFEST = "swarm.json"
HMAC_FILE = "swarm.key"


class KeysError(ValueError):
    """A key directory cannot be created or read (the message names the file)."""


def agent_name(agent_id: int) -> str:
    """The common name of agent ``agent_id``'s certificate."""
    return f"agent-{int(agent_id)}"


def _write_private(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` mode 0600 from the first byte: a fresh file beside it (never
    through a symlink), then renamed over ``path``."""
    tmp = path.with_name(f".{path.name}.{secrets.token_hex(4)}.tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o600)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def _san(hosts: Sequence[str]):
    from cryptography import x509

    names: list = []
    for h in ("localhost", "127.0.0.1", *hosts):
        try:
            entry = x509.IPAddress(ipaddress.ip_address(h))
        except ValueError:
            entry = x509.DNSName(h)
        if entry not in names:
            names.append(entry)
    return x509.SubjectAlternativeName(names)


def init_keys(
    directory: str | Path,
    n_agents: int,
    *,
    swarm: str = "emberline",
    hosts: Sequence[str] = (),
    force: bool = False,
    valid_days: int = 365,
) -> list[Path]:
    """Create a key directory for a team of ``n_agents``; the files written.

    Raises
    ------
    KeysError
        ``n_agents`` is not in 1..255, or the directory already holds keys and ``force`` is
        false (nothing is overwritten then).
    """
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

    if not 1 <= int(n_agents) <= 255:
        raise KeysError(f"--agents must be in 1..255, got {n_agents}")
    if not 1 <= int(valid_days) <= 3650:
        raise KeysError(f"--days must be in 1..3650, got {valid_days}")
    for h in hosts:
        if not h or not all(c.isascii() and (c.isalnum() or c in ".-:") for c in h):
            raise KeysError(
                f"--host {h!r}: want a host name (ASCII letters, digits, '.', '-') or an IP address"
            )
    root = Path(directory)
    if root.exists() and not root.is_dir():
        raise KeysError(f"{root} is a file, not a key directory")
    names = [ROUTER, GROUND, RECORDER, *(agent_name(k) for k in range(n_agents))]
    planned = [root / f for f in ("ca.pem", "ca.key", HMAC_FILE, MANIFEST)]
    planned += [root / f"{n}.{ext}" for n in names for ext in ("pem", "key")]
    existing = [p for p in planned if p.exists()]
    if existing and not force:
        raise KeysError(
            f"{root} already holds keys ({existing[0].name} and {len(existing) - 1} more); "
            "pass --force to replace them"
        )
    try:
        if root.is_dir():
            if root.stat().st_mode & 0o077:
                raise KeysError(
                    f"{root} is open to other users (mode {root.stat().st_mode & 0o777:o}): "
                    "chmod 700 it, or name a new directory"
                )
        else:
            root.mkdir(mode=0o700, parents=True)
    except OSError as exc:
        raise KeysError(f"cannot create {root}: {exc.strerror}") from None
    now = dt.datetime.now(dt.UTC)
    start, end = now - dt.timedelta(minutes=5), now + dt.timedelta(days=valid_days)

    def name(cn: str):
        return x509.Name(
            [
                x509.NameAttribute(NameOID.ORGANIZATION_NAME, f"Emberline swarm {swarm}"),
                x509.NameAttribute(NameOID.COMMON_NAME, cn),
            ]
        )

    def pem_key(key) -> bytes:
        return key.private_bytes(
            serialization.Encoding.PEM,
            serialization.PrivateFormat.PKCS8,
            serialization.NoEncryption(),
        )

    ca_key = ec.generate_private_key(ec.SECP256R1())
    ca_name = name(f"{swarm} swarm CA")
    ca = (
        x509.CertificateBuilder()
        .subject_name(ca_name)
        .issuer_name(ca_name)
        .public_key(ca_key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(start)
        .not_valid_after(end)
        .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
        .add_extension(
            x509.KeyUsage(
                digital_signature=True,
                key_cert_sign=True,
                crl_sign=True,
                content_commitment=False,
                key_encipherment=False,
                data_encipherment=False,
                key_agreement=False,
                encipher_only=False,
                decipher_only=False,
            ),
            critical=True,
        )
        .add_extension(x509.SubjectKeyIdentifier.from_public_key(ca_key.public_key()), False)
        .sign(ca_key, hashes.SHA256())
    )
    written: list[Path] = []

    def out(path: Path, data: bytes) -> None:
        _write_private(path, data)
        written.append(path)

    out(root / "ca.pem", ca.public_bytes(serialization.Encoding.PEM))
    out(root / "ca.key", pem_key(ca_key))
    san = _san(hosts)
    for cn in names:
        key = ec.generate_private_key(ec.SECP256R1())
        builder = (
            x509.CertificateBuilder()
            .subject_name(name(cn))
            .issuer_name(ca_name)
            .public_key(key.public_key())
            .serial_number(x509.random_serial_number())
            .not_valid_before(start)
            .not_valid_after(end)
            .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
            .add_extension(
                x509.AuthorityKeyIdentifier.from_issuer_public_key(ca_key.public_key()), False
            )
        )
        if cn == ROUTER:
            # only a router serves: its names, and both usages (it also joins other routers)
            usages = [ExtendedKeyUsageOID.SERVER_AUTH, ExtendedKeyUsageOID.CLIENT_AUTH]
            builder = builder.add_extension(san, critical=False)
        else:
            # a client only: no name to serve under, so it cannot pose as a router
            usages = [ExtendedKeyUsageOID.CLIENT_AUTH]
        cert = builder.add_extension(x509.ExtendedKeyUsage(usages), critical=False).sign(
            ca_key, hashes.SHA256()
        )
        out(root / f"{cn}.pem", cert.public_bytes(serialization.Encoding.PEM))
        out(root / f"{cn}.key", pem_key(key))
    out(root / HMAC_FILE, (secrets.token_bytes(32).hex() + "\n").encode())
    manifest = {
        "swarm": swarm,
        "agents": int(n_agents),
        "hosts": list(hosts),
        "not_after": end.isoformat(timespec="seconds"),
    }
    out(root / MANIFEST, (json.dumps(manifest, indent=2) + "\n").encode())
    return written


def read_manifest(directory: str | Path) -> dict:
    """``swarm.json`` of a key directory: ``{"swarm", "agents", "hosts", "not_after"}``."""
    path = Path(directory) / MANIFEST
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise KeysError(
            f"{path} is missing: {directory} is not a key directory (emberline keys init)"
        ) from None
    except (OSError, ValueError) as exc:
        raise KeysError(f"{path}: {exc}") from None
    if not isinstance(data, dict) or not isinstance(data.get("agents"), int):
        raise KeysError(f"{path}: no team size ('agents')")
    if not isinstance(data.get("swarm"), str):
        raise KeysError(f"{path}: no swarm name ('swarm')")
    return data
