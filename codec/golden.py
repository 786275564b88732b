"""Golden test vectors: one table that the tests drive both ways and that ``SPEC.md`` quotes.

Every value here is exactly representable on the wire, so ``decode(bytes.fromhex(hex))``
equals the message and ``encode(message)`` equals the bytes. ``python -m codec.golden``
prints the SPEC.md section (the tests check that SPEC.md carries the same hex).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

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

__all__ = ["GOLDEN_KEY", "GOLDEN_VECTORS", "GoldenVector", "spec_section"]

#: The key of the signed vectors.
GOLDEN_KEY = AuthKey(key_id=7, secret=b"emberline golden key")


@dataclass(frozen=True)
class GoldenVector:
    name: str
    message: Guidance | State
    signed: bool
    hex: str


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
    ),
    GoldenVector(
        "state-follower",
        State(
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
        ),
        False,
        "22000300070000ea600002010afff7fe000cfd0017708000015effe70000cc9900fa6526",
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
    ),
)


def spec_section() -> str:
    """The golden-vector table of SPEC.md, in Markdown."""
    lines = ["| name | signed | frame (hex) |", "|---|---|---|"]
    for v in GOLDEN_VECTORS:
        lines.append(f"| `{v.name}` | {'yes' if v.signed else 'no'} | `{v.hex}` |")
    return "\n".join(lines)


if __name__ == "__main__":
    print(spec_section())
