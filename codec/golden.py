"""Golden test vectors: the one table that the tests drive and that ``SPEC.md`` quotes.

Three kinds, all here and nowhere else:

* `GOLDEN_VECTORS` and `EDGE_VECTORS` (`GoldenVector`): every value is exactly representable
  on the wire, so ``encode(message, key=vector.key) == bytes.fromhex(hex)`` and
  ``decode(bytes.fromhex(hex), key=vector.key) == message``, both ways. `GOLDEN_VECTORS` are
  unsigned or signed with `GOLDEN_KEY` (other test modules take them as their seeds);
  `EDGE_VECTORS` pin the cases those do not reach (Rice escapes, a one-vertex polyline, an
  inexact anchor division, the cell limit, the int24 extremes, a key id derived from a secret).
* `ACCEPT_VECTORS` (`AcceptVector`): frames the encoder never writes that ``decode`` accepts
  anyway; ``decode(hex) == message``, and ``encode(message)`` gives other bytes.
* `REJECT_VECTORS` (`RejectVector`): frames ``decode`` must refuse, with the error class and a
  fragment of its message (and the key the receiver holds, where that matters).

`codec.spec_vectors` renders them as SPEC.md's golden-vector section, which
``tests/codec/test_golden.py`` checks SPEC.md holds exactly. ``python -m codec.golden`` prints
it; ``python -m codec.golden --write`` rewrites it in SPEC.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from codec.errors import AuthError, DecodeError
from codec.messages import (
    AuthKey,
    GnssStatus,
    Guidance,
    Mode,
    Polyline,
    Pose,
    Role,
    State,
)

__all__ = [
    "ACCEPT_VECTORS",
    "ALL_VECTORS",
    "DERIVED_SECRET",
    "EDGE_VECTORS",
    "GOLDEN_KEY",
    "GOLDEN_VECTORS",
    "REJECT_VECTORS",
    "AcceptVector",
    "GoldenVector",
    "RejectVector",
]

#: The key of the signed vectors.
GOLDEN_KEY = AuthKey(key_id=7, secret=b"emberline golden key")
#: The same secret given alone (``key=DERIVED_SECRET``): its key id is derived, 68 (0x44).
DERIVED_SECRET = GOLDEN_KEY.secret


@dataclass(frozen=True)
class GoldenVector:
    """A message and its frame, both ways. ``signed`` without ``secret``: `GOLDEN_KEY`."""

    name: str
    message: Guidance | State
    signed: bool
    hex: str
    covers: str = ""
    #: The bare secret the frame is signed with (its key id derived), instead of GOLDEN_KEY.
    secret: bytes | None = None

    @property
    def key(self) -> AuthKey | bytes | None:
        """What ``encode`` and ``decode`` take as ``key=`` for this vector."""
        if self.secret is not None:
            return self.secret
        return GOLDEN_KEY if self.signed else None


@dataclass(frozen=True)
class AcceptVector:
    """A frame the encoder never writes that ``decode`` (without a key) accepts as ``message``."""

    name: str
    hex: str
    message: Guidance | State
    why: str


@dataclass(frozen=True)
class RejectVector:
    """A frame ``decode(frame, key=key)`` refuses with ``error`` (``reason`` for AuthError),
    its message containing ``fragment``."""

    name: str
    hex: str
    error: type[DecodeError]
    fragment: str
    why: str
    key: AuthKey | None = None
    reason: str | None = None


_FRONT = Polyline(
    points=((105.0, 48.0), (112.5, 50.25), (118.0, 57.5), (116.75, 66.0), (108.25, 69.0)),
    closed=True,
)
# An open front with one long jump (long Rice quotients on both axes).
_GAPPED = Polyline(
    points=(
        (90.0, 20.0),
        (91.5, 21.0),
        (93.0, 22.25),
        (94.25, 23.75),
        (95.75, 24.5),
        (150.0, -5.25),
        (151.5, -6.0),
        (152.75, -7.25),
    ),
    closed=False,
)

# A front cut by the camera footprint's east edge (x = 140 m): segment 1 runs along it.
_CUT = Polyline(
    points=((120.0, 40.0), (140.0, 45.0), (140.0, 60.0), (125.0, 65.0), (112.5, 52.5)),
    closed=True,
    border=((1, 1),),
)

#: the follower's beacon of `state-follower`, reused by the vectors that differ from it
_FOLLOWER = State(
    sender=3,
    seq=7,
    ts_ms=60000,
    term=2,
    leader=1,
    role=Role.FOLLOWER,
    mode=Mode.DEGRADED,
    pose=Pose(-20.5, 33.25, 60.0, -math.pi),
    vx_mps=3.5,
    vy_mps=-0.25,
    vz_mps=0.0,
    health=0.8,
    gnss=GnssStatus.DEGRADED,
    battery_frac=0.6,
    pos_sigma_m=2.5,
)

GOLDEN_VECTORS: tuple[GoldenVector, ...] = (
    GoldenVector(
        "guidance-empty",
        Guidance(
            sender=0,
            seq=1,
            ts_ms=1000,
            term=1,
            gsd_m=0.25,
            eps_m=0.75,
            pose=Pose(100.0, 50.0, 80.0, 0.0),
            v_mps=12.5,
            polylines=(),
        ),
        False,
        "2100000001000003e8000100fa02ee002710001388001f40000004e200760e",
        "the fixed part alone, no polylines",
    ),
    GoldenVector(
        "guidance-two-fronts",
        Guidance(
            sender=2,
            seq=65535,
            ts_ms=4294967295,
            term=3,
            gsd_m=0.25,
            eps_m=0.75,
            pose=Pose(100.0, 50.0, 80.0, math.pi / 2),
            v_mps=-1.5,
            polylines=(_FRONT, _GAPPED),
        ),
        False,
        "210002ffffffffffff000300fa02ee002710001388001f404000ff6a028086494152e4406e9355ba4039d047065184041010c181fd57f47dbfce0418f9e8",
        "a closed and an open front; seq and ts_ms at their maxima; long Rice codes (no escape)",
    ),
    GoldenVector(
        "guidance-signed",
        Guidance(
            sender=1,
            seq=42,
            ts_ms=123456,
            term=2,
            gsd_m=0.125,
            eps_m=0.5,
            pose=Pose(-250.5, 1234.25, 95.75, -math.pi / 4),
            v_mps=10.0,
            polylines=(Polyline(((-240.0, 1230.0), (-236.5, 1241.125), (-250.0, 1250.0)), True),),
        ),
        True,
        "210101002a0001e2400002007d01f4ff9e2601e221002567e00003e80180485271191c7ff1781500078bc8f0d6eeab2079",
        "the auth trailer (explicit key id 7); a negative anchor of exact division",
    ),
    GoldenVector(
        "guidance-footprint",
        Guidance(
            sender=0,
            seq=7,
            ts_ms=20000,
            term=1,
            gsd_m=0.25,
            eps_m=0.75,
            pose=Pose(100.0, 50.0, 80.0, 0.0),
            v_mps=10.0,
            polylines=(_CUT,),
            footprint=((60.0, 20.0), (140.0, 20.0), (140.0, 80.0), (60.0, 80.0)),
            confidence=0.8,
        ),
        False,
        "210200000700004e20000100fa02ee002710001388001f40000003e8018088427419b40a2de6add889c0801e011104fe70fed40190fed40190012cfe70012c02060001000100010301ccada3",
        "the extension block: FOOTPRINT, BORDER, CONFIDENCE",
    ),
    GoldenVector(
        "state-follower",
        _FOLLOWER,
        False,
        "22000300070000ea600002010afff7fe000cfd0017708000015effe70000cc9900fa6526",
        "a State: yaw -pi, mode and gnss DEGRADED",
    ),
    GoldenVector(
        "state-leader-signed",
        State(
            sender=0,
            seq=1000,
            ts_ms=3600000,
            term=9,
            leader=255,
            role=Role.LEADER,
            mode=Mode.NOMINAL,
            pose=Pose(0.0, 0.0, 100.0, 0.0),
            vx_mps=12.0,
            vy_mps=0.0,
            vz_mps=-0.5,
            health=1.0,
            gnss=GnssStatus.NOMINAL,
            battery_frac=0.2,
            pos_sigma_m=0.5,
        ),
        True,
        "22010003e80036ee800009ff40000000000000002710000004b00000ffceff330032073d331cc16a2ba77c",
        "a signed State; leader 255 (none)",
    ),
)


# An open line whose last step jumps 150 m east and 101 m south: one code per axis beyond the
# Rice parameter the other steps call for (k_x 0, k_y 1), so each is an escape.
_JUMP = Polyline(
    points=((100.0, 50.0), (100.25, 50.5), (100.75, 50.75), (101.0, 51.25), (251.0, -49.75)),
    closed=False,
)
# The top cell of the 4 mm grid, 20971518 = (2 * 83886070 + 4) // (2 * 4), decodes 2 mm beyond
# the 83886.07 m limit.
_TOP_CELL_M = 20971518 * 0.004

EDGE_VECTORS: tuple[GoldenVector, ...] = (
    GoldenVector(
        "guidance-escapes",
        Guidance(0, 2, 1200, 1, 0.25, 0.75, Pose(100.0, 50.0, 80.0, 0.0), 12.5, (_JUMP,)),
        False,
        "2100000002000004b0000100fa02ee002710001388001f40000004e2010081080ecf0cffff5963fffea950cd2a",
        "a Rice escape on each axis (x: z 1200, k 0; y: z 809, k 1)",
    ),
    GoldenVector(
        "guidance-one-vertex",
        Guidance(
            0,
            3,
            1400,
            1,
            0.25,
            0.75,
            Pose(100.0, 50.0, 80.0, 0.0),
            12.5,
            (
                Polyline(((97.5, 52.25),), False),
                Polyline(((110.0, 40.0), (112.5, 41.0)), False),
            ),
        ),
        False,
        "210000000300000578000100fa02ee002710001388001f40000004e20200054298013a2740cb4c00b2ef",
        "a one-vertex polyline (no Rice parameters), then a two-vertex one (k from its only code)",
    ),
    GoldenVector(
        "guidance-negative-anchor",
        Guidance(
            4,
            300,
            61000,
            5,
            0.15,
            0.45,
            Pose(-100.07, -33.33, 45.5, 0.0),
            -3.0,
            (
                Polyline(
                    (
                        (-100.05, -33.15),
                        (-99.0, -34.5),
                        (-98.25, -34.199999999999996),
                        (-100.2, -33.449999999999996),
                    ),
                    True,
                ),
            ),
        ),
        False,
        "210004012c0000ee480005009601c2ffd8e9fff2fb0011c60000fed40180628d33b621977800ffa6",
        "gsd 0.15 m (not exact in binary): vertex = c * 0.15, not c * 150 / 1000; "
        "anchors of inexact division, floored: -100070 // 150 = -668, -33330 // 150 = -223",
    ),
    GoldenVector(
        "guidance-cell-limit",
        Guidance(
            0,
            4,
            1600,
            1,
            0.004,
            0.004,
            Pose(0.0, 0.0, 80.0, 0.0),
            12.5,
            (Polyline(((_TOP_CELL_M, -_TOP_CELL_M), (-_TOP_CELL_M, _TOP_CELL_M)), False),),
        ),
        False,
        "210000000400000640000100040004000000000000001f40000004e201003a3ffffee8fffff9ffffffb3ffffe3ffff67ffffc83857",
        "gsd 4 mm: the extreme cells +-20971518 decode to +-83886.072 m; escapes with k = 15",
    ),
    GoldenVector(
        "state-extremes",
        State(
            sender=254,
            seq=0,
            ts_ms=0,
            term=65535,
            leader=255,
            role=Role.CANDIDATE,
            mode=Mode.SAFE_HOLD,
            pose=Pose(-83886.08, 83886.07, -0.01, -math.pi),
            vx_mps=-327.68,
            vy_mps=327.67,
            vz_mps=0.01,
            health=1 / 255,
            gnss=GnssStatus.LOST,
            battery_frac=254 / 255,
            pos_sigma_m=655.35,
        ),
        False,
        "2200fe000000000000ffffffa48000007fffffffffff800080007fff000101feffff1efa",
        "int24 and int16 extremes (x -83886.08 m), the largest enum values",
    ),
    GoldenVector(
        "state-derived-key",
        replace(_FOLLOWER, seq=8, ts_ms=60200),
        True,
        "22010300080000eb280002010afff7fe000cfd0017708000015effe70000cc9900fa44f51016cf98e863ed",
        "signed with the bare secret: key id SHA-256(b'emberline key id' + secret)[0] = 0x44 = 68",
        secret=DERIVED_SECRET,
    ),
)

#: Every vector that holds both ways.
ALL_VECTORS: tuple[GoldenVector, ...] = GOLDEN_VECTORS + EDGE_VECTORS

_EMPTY = GOLDEN_VECTORS[0].message

ACCEPT_VECTORS: tuple[AcceptVector, ...] = (
    AcceptVector(
        "accept-noncanonical-rice-k",
        "2100000001000003e8000100fa02ee002710001388001f40000004e2010021098100c03b",
        Guidance(
            0,
            1,
            1000,
            1,
            0.25,
            0.75,
            Pose(100.0, 50.0, 80.0, 0.0),
            12.5,
            (Polyline(((100.0, 50.0), (100.25, 50.0)), False),),
        ),
        "k_x 3 where the encoder takes 0: the decoder reads any k in 0..15",
    ),
    AcceptVector(
        "accept-empty-extension",
        "2102000001000003e8000100fa02ee002710001388001f40000004e20000e1bc",
        _EMPTY,
        "flag bit 1 with L = 0: an empty block is no block",
    ),
    AcceptVector(
        "accept-unknown-tlvs",
        "2102000001000003e8000100fa02ee002710001388001f40000004e2000809000902abcd02001dcf",
        _EMPTY,
        "unknown type 9 twice (length 0, then 2) is skipped; BORDER of length 0 lists no runs",
    ),
    AcceptVector(
        "accept-state-extension",
        "22020300070000ea600002010afff7fe000cfd0017708000015effe70000cc9900fa030100ff9b5a",
        _FOLLOWER,
        "a State's block is skipped whole, its TLVs unread (01 00 would be a bad FOOTPRINT)",
    ),
    AcceptVector(
        "accept-signed-unverified",
        "210101002a0001e2400002007d01f4ff9e2601e221002567e00003e80180485271191c7ff1781500078bc8f0d6eeaa3058",
        GOLDEN_VECTORS[2].message,
        "guidance-signed with its tag's last bit flipped (CRC redone): without a key, unchecked",
    ),
)

_E = "2100000001000003e8000100fa02ee002710001388001f40000004e2"  # guidance-empty up to v_mps

REJECT_VECTORS: tuple[RejectVector, ...] = (
    RejectVector(
        "reject-bad-crc",
        _E + "00760f",
        DecodeError,
        "CRC mismatch",
        "guidance-empty with the CRC's last bit flipped",
    ),
    RejectVector(
        "reject-short-frame",
        "2100000001000003e800329a",
        DecodeError,
        "shorter than the 13-byte minimum",
        "12 bytes (CRC valid): less than a header and a CRC",
    ),
    RejectVector(
        "reject-truncated-body",
        "2100000001000003e8000100fa02ee0027100013af5b",
        DecodeError,
        "body of 20 bytes is shorter than the 29-byte minimum",
        "a Guidance cut after 20 bytes, CRC redone",
    ),
    RejectVector(
        "reject-truncated-polyline-header",
        _E + "01662f",
        DecodeError,
        "polyline 0: header truncated",
        "one polyline announced, no stream",
    ),
    RejectVector(
        "reject-truncated-rice-code",
        _E + "01002108079c04",
        DecodeError,
        "polyline 0: 2 vertices do not fit in the data",
        "the stream ends inside a unary run shorter than 16 (3 ones, no zero)",
    ),
    RejectVector(
        "reject-unary-run-at-end",
        _E + "0100210807fffff86317",
        DecodeError,
        "polyline data truncated",
        "24 ones and a zero at the end (k 0): an escape whose length field (11111 = 31) "
        "promises 30 more bits than there are",
    ),
    RejectVector(
        "reject-version-1",
        "1100000001000003e8000100fa02ee002710001388001f40000004e20066be",
        DecodeError,
        "unknown version 1",
        "kind 0x11: version 1",
    ),
    RejectVector(
        "reject-unknown-type",
        "2300000001000003e8000100fa02ee002710001388001f40000004e20087e3",
        DecodeError,
        "unknown message type 3",
        "kind 0x23: type 3",
    ),
    RejectVector(
        "reject-reserved-flag",
        "2104000001000003e8000100fa02ee002710001388001f40000004e200e45e",
        DecodeError,
        "reserved flag bits set: 0x04",
        "flags bit 2",
    ),
    RejectVector(
        "reject-sender-255",
        "2100ff0001000003e8000100fa02ee002710001388001f40000004e20066a0",
        DecodeError,
        "sender: 255 outside [0, 254]",
        "sender 255 (none)",
    ),
    RejectVector(
        "reject-gsd-zero",
        "2100000001000003e80001000002ee002710001388001f40000004e2007ad5",
        DecodeError,
        "gsd_m: 0 outside [1, 65535]",
        "gsd_mm 0",
    ),
    RejectVector(
        "reject-status-reserved-bit",
        "22000300070000ea600002010bfff7fe000cfd0017708000015effe70000cc9900fa08fe",
        DecodeError,
        "reserved bit set",
        "state-follower with status bit 0 set",
    ),
    RejectVector(
        "reject-non-zero-padding",
        _E + "0100010ccdae",
        DecodeError,
        "non-zero padding after the polylines",
        "a one-vertex polyline (21 bits), then padding 100",
    ),
    RejectVector(
        "reject-non-canonical-escape",
        _E + "0100210807fff880051f",
        DecodeError,
        "escaped value fits the Rice code",
        "16 ones, then varlen(1) with k 0: z >> k = 1 < 16",
    ),
    RejectVector(
        "reject-varlen-length-0",
        _E + "01000008be1b",
        DecodeError,
        "polyline varlen with zero length",
        "start_x with B = 00000",
    ),
    RejectVector(
        "reject-vertex-outside",
        "2100000001000003e80001000102ee000000000000001f40000004e201001c3ffffde12a8c",
        DecodeError,
        "vertex outside",
        "gsd 1 mm, pose (0, 0): cell 83886071, one beyond the limit 83886070",
    ),
    RejectVector(
        "reject-trailing-byte",
        _E + "00001051",
        DecodeError,
        "trailing bytes after the body",
        "guidance-empty and one more byte",
    ),
    RejectVector(
        "reject-extension-overrun",
        "2102000001000003e8000100fa02ee002710001388001f40000004e2000501bedb",
        DecodeError,
        "extension block: 5 bytes announced, 1 present",
        "L = 5 with one byte after it",
    ),
    RejectVector(
        "reject-tlv-overrun",
        "2102000001000003e8000100fa02ee002710001388001f40000004e20006030105090301c9bf",
        DecodeError,
        "TLV 9 announces 3 bytes",
        "the TLVs do not fill L exactly: the last one runs past it",
    ),
    RejectVector(
        "reject-duplicate-tlv",
        "2102000001000003e8000100fa02ee002710001388001f40000004e200060301050301052898",
        DecodeError,
        "TLV 3 appears twice",
        "CONFIDENCE twice",
    ),
    RejectVector(
        "reject-bad-tag",
        "210101002a0001e2400002007d01f4ff9e2601e221002567e00003e80180485271191c7ff1781500078bc8f0d6eeaa3058",
        AuthError,
        "authentication tag mismatch",
        "accept-signed-unverified, with the key held",
        key=GOLDEN_KEY,
        reason="bad_tag",
    ),
    RejectVector(
        "reject-unknown-key-id",
        "22010003e80036ee800009ff40000000000000002710000004b00000ffceff330032073d331cc16a2ba77c",
        AuthError,
        "key id 7, which is not ours",
        "state-leader-signed at a receiver holding only key id 8 (same secret)",
        key=AuthKey(8, GOLDEN_KEY.secret),
        reason="bad_tag",
    ),
    RejectVector(
        "reject-unsigned",
        _E + "00760e",
        AuthError,
        "message is not signed",
        "guidance-empty at a receiver holding a key",
        key=GOLDEN_KEY,
        reason="unsigned",
    ),
)


if __name__ == "__main__":
    from codec.spec_vectors import main

    main()
