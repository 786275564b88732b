"""TLS with mutual authentication on every Zenoh link (``--tls DIR``).

``identity(DIR, name)`` picks one certificate of a key directory (``transport.pki``);
``zenoh_config(tls=...)`` turns it into Zenoh's ``transport.link.tls`` settings: the swarm CA
as the only root, mutual authentication on, the identity's key and certificate on both the
listening and the connecting side. A session without a certificate from the swarm CA cannot
complete the handshake, so it never opens a session with a router or peer of the team.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from transport.pki import KeysError

__all__ = ["TlsIdentity", "identity", "tls_endpoint", "tls_link_settings"]


@dataclass(frozen=True)
class TlsIdentity:
    """The CA, the certificate and its private key of one member of the team."""

    common_name: str
    ca_path: str
    cert_path: str
    key_path: str


def identity(directory: str | Path, name: str) -> TlsIdentity:
    """Identity ``name`` (``router``, ``agent-3``, ``ground``, ``recorder``) of a key directory.

    Raises
    ------
    KeysError
        A file is missing; the message names it.
    """
    root = Path(directory)
    paths = [root / "ca.pem", root / f"{name}.pem", root / f"{name}.key"]
    for p in paths:
        if not p.is_file():
            hint = "" if (root / "ca.pem").is_file() else " (emberline keys init DIR)"
            raise KeysError(f"--tls {directory}: {p.name} is missing{hint}")
    return TlsIdentity(name, *(str(p.resolve()) for p in paths))


def tls_endpoint(endpoint: str) -> str:
    """``tcp/HOST:PORT`` → ``tls/HOST:PORT``; a ``tls/`` endpoint unchanged.

    Raises
    ------
    ValueError
        Any other protocol (UDP or QUIC links are not authenticated by this module).
    """
    proto, sep, rest = endpoint.partition("/")
    if not sep or proto not in ("tcp", "tls"):
        raise ValueError(f"with --tls, endpoints are tls/HOST:PORT (or tcp/...), not {endpoint!r}")
    return f"tls/{rest}"


def tls_link_settings(ident: TlsIdentity) -> dict:
    """Zenoh's ``transport.link.tls`` object for ``ident`` (mutual authentication)."""
    return {
        "root_ca_certificate": ident.ca_path,
        "enable_mtls": True,
        "listen_private_key": ident.key_path,
        "listen_certificate": ident.cert_path,
        "connect_private_key": ident.key_path,
        "connect_certificate": ident.cert_path,
        "verify_name_on_connect": True,
    }
