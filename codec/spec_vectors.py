"""SPEC.md's golden-vector section, rendered from the one table in `codec.golden`.

`spec_section` is the text between SPEC.md's two markers (`BEGIN`, `END`): every vector with its
decoded values and wire integers (Guidance vectors with their anchors, cells, Rice parameters,
codes and padding), the accept-only frames and the reject frames with their errors.
``tests/codec/test_golden.py`` checks that SPEC.md holds exactly this text;
``python -m codec.golden --write`` (or ``python -m codec.spec_vectors --write``) rewrites it.
"""

from __future__ import annotations

import sys
from pathlib import Path

from codec.bits import _plan
from codec.golden import ACCEPT_VECTORS, ALL_VECTORS, GOLDEN_KEY, REJECT_VECTORS
from codec.grid import to_grid
from codec.messages import Guidance, Pose, State

__all__ = ["BEGIN", "END", "SPEC", "main", "spec_section"]


BEGIN = "<!-- BEGIN golden vectors: rendered by `python -m codec.golden`, do not edit -->"
END = "<!-- END golden vectors -->"
SPEC = Path(__file__).with_name("SPEC.md")


def _int(frame: bytes, at: int, n: int, signed: bool = False) -> int:
    return int.from_bytes(frame[at : at + n], "big", signed=signed)


def _num(value: float) -> str:
    return repr(value)


def _pose_lines(frame: bytes, at: int, pose: Pose) -> str:
    x, y, z = (_int(frame, at + 3 * i, 3, True) for i in range(3))
    yaw = _int(frame, at + 9, 2, True)
    return (
        f"pose x_m {_num(pose.x_m)} ({x}), y_m {_num(pose.y_m)} ({y}), "
        f"z_m {_num(pose.z_m)} ({z}), yaw_rad {_num(pose.yaw_rad)} ({yaw})"
    )


def _header_line(frame: bytes, msg: Guidance | State) -> str:
    return (
        f"kind 0x{frame[0]:02x}, flags 0x{frame[1]:02x}, sender {msg.sender}, seq {msg.seq}, "
        f"ts_ms {msg.ts_ms}, term {msg.term}"
    )


def _polyline_lines(frame: bytes, msg: Guidance, detail: bool) -> list[str]:
    gsd_mm = _int(frame, 11, 2)
    x_cm, y_cm = _int(frame, 15, 3, True), _int(frame, 18, 3, True)
    ax, ay = x_cm * 10 // gsd_mm, y_cm * 10 // gsd_mm
    out = [
        f"- anchor cell ({ax}, {ay}) = ({x_cm}·10 div {gsd_mm}, {y_cm}·10 div {gsd_mm}), "
        f"{len(msg.polylines)} polyline(s)"
    ]
    total = 0
    cells_of = to_grid(msg.polylines, gsd_mm / 1000)
    for i, (poly, cells) in enumerate(zip(msg.polylines, cells_of, strict=True)):
        _, cx, cy = cells
        points = " ".join(f"({_num(x)}, {_num(y)})" for x, y in poly.points)
        kind = "closed" if poly.closed else "open"
        count = f"{len(cx)} vertices" if len(cx) > 1 else "1 vertex"
        out.append(f"- polyline {i}: {kind}, {count} {points}")
        out.append(f"  - cells x {' '.join(map(str, cx))}; y {' '.join(map(str, cy))}")
        if not detail:
            continue
        sx, sy, bits, zx, zy, kx, ky = _plan(cells, ax, ay)
        head = 11 + 4 + (sx + 1).bit_length() + 4 + (sy + 1).bit_length() + (8 if zx else 0)
        total += bits
        line = f"  - start zigzag ({sx}, {sy}); header {head} bits"
        if zx:
            esc_x = [z for z in zx if z >> kx >= 16]
            esc_y = [z for z in zy if z >> ky >= 16]
            line += (
                f"; k_x {kx}, k_y {ky}; codes x {' '.join(map(str, zx))} "
                f"(escaped: {' '.join(map(str, esc_x)) or 'none'}), "
                f"y {' '.join(map(str, zy))} (escaped: {' '.join(map(str, esc_y)) or 'none'}); "
                f"{bits - head} code bits"
            )
        out.append(line)
    if detail:
        pad = -total % 8
        nbytes = (total + pad) // 8
        out.append(f"- stream {total} bits + {pad} zero bits of padding = {nbytes} bytes")
        if frame[1] & 2:
            out.append(_extension_line(frame, 29 + nbytes))
    return out


def _extension_line(frame: bytes, at: int) -> str:
    """The extension block at ``at``: its length and its TLVs, as they travel."""
    block = frame[at + 1 : at + 1 + frame[at]]
    tlvs, i = [], 0
    while i < len(block):
        n = block[i + 1]
        tlvs.append(f"type {block[i]} length {n} `{block[i + 2 : i + 2 + n].hex()}`")
        i += 2 + n
    return f"- extension block L = {len(block)}: " + "; ".join(tlvs)


def _message_lines(frame: bytes, msg: Guidance | State, detail: bool) -> list[str]:
    """The decoded values (wire integers, read from the frame, in parentheses)."""
    out = [f"- {_header_line(frame, msg)}"]
    if isinstance(msg, Guidance):
        v = _int(frame, 26, 2, True)
        out.append(
            f"- gsd_m {_num(msg.gsd_m)} ({_int(frame, 11, 2)}), "
            f"eps_m {_num(msg.eps_m)} ({_int(frame, 13, 2)}), {_pose_lines(frame, 15, msg.pose)}, "
            f"v_mps {_num(msg.v_mps)} ({v})"
        )
        out += _polyline_lines(frame, msg, detail)
        if msg.footprint:
            corners = " ".join(f"({_num(x)}, {_num(y)})" for x, y in msg.footprint)
            out.append(f"- footprint {corners}")
        if msg.confidence is not None:
            out.append(f"- confidence {_num(msg.confidence)}")
        borders = [(i, p.border) for i, p in enumerate(msg.polylines) if p.border]
        for i, runs in borders:
            out.append(f"- border runs of polyline {i}: {' '.join(map(str, runs))}")
    else:
        s = frame[12]
        out.append(
            f"- leader {msg.leader}, status 0x{s:02x} (role {msg.role.name}, mode {msg.mode.name}, "
            f"gnss {msg.gnss.name}), {_pose_lines(frame, 13, msg.pose)}"
        )
        out.append(
            f"- vx_mps {_num(msg.vx_mps)} ({_int(frame, 24, 2, True)}), "
            f"vy_mps {_num(msg.vy_mps)} ({_int(frame, 26, 2, True)}), "
            f"vz_mps {_num(msg.vz_mps)} ({_int(frame, 28, 2, True)}), "
            f"health {_num(msg.health)} ({frame[30]}), "
            f"battery_frac {_num(msg.battery_frac)} ({frame[31]}), "
            f"pos_sigma_m {_num(msg.pos_sigma_m)} ({_int(frame, 32, 2)})"
        )
    if frame[1] & 1:
        out.append(f"- key id {frame[-9]}, tag {frame[-8:-2].hex()}")
    out.append(f"- crc {frame[-2:].hex()}")
    return out


def _vector_table(vectors) -> list[str]:
    lines = ["| name | key | bytes | frame (hex) |", "|---|---|---|---|"]
    for v in vectors:
        if v.secret is not None:
            key = f"secret `{v.secret.decode()}` alone"
        else:
            key = f"key id {GOLDEN_KEY.key_id}" if v.signed else "none"
        lines.append(f"| `{v.name}` | {key} | {len(v.hex) // 2} | `{v.hex}` |")
    return lines


def spec_section() -> str:
    """The golden-vector section of SPEC.md (between `BEGIN` and `END`), in Markdown."""
    lines = [BEGIN, "", "### Vectors that hold both ways", ""]
    lines += _vector_table(ALL_VECTORS)
    lines += ["", "Decoded values, wire integers in parentheses:", ""]
    for v in ALL_VECTORS:
        frame = bytes.fromhex(v.hex)
        lines.append(f"`{v.name}`: {v.covers}.")
        lines.append("")
        lines += _message_lines(frame, v.message, detail=True)
        lines.append("")
    lines += [
        "### Frames the encoder never writes that `decode` accepts",
        "",
        "Each decodes (without a key) to the message listed, which re-encodes to other bytes.",
        "",
        "| name | frame (hex) | why |",
        "|---|---|---|",
    ]
    lines += [f"| `{a.name}` | `{a.hex}` | {a.why} |" for a in ACCEPT_VECTORS]
    lines.append("")
    for a in ACCEPT_VECTORS:
        lines.append(f"`{a.name}` decodes to:")
        lines.append("")
        lines += _message_lines(bytes.fromhex(a.hex), a.message, detail=False)
        lines.append("")
    lines += [
        "### Frames that `decode` rejects",
        "",
        "Every one has a valid CRC but `reject-bad-crc`, so each reaches the check it names. The "
        'error is the class `decode` raises and a fragment of its message; "key held" is the '
        "`key=` given to `decode`.",
        "",
        "| name | key held | frame (hex) | error | why |",
        "|---|---|---|---|---|",
    ]
    for r in REJECT_VECTORS:
        key = "none" if r.key is None else f"key id {r.key.key_id}"
        error = r.error.__name__ + (f" (`reason` `{r.reason}`)" if r.reason else "")
        lines.append(f'| `{r.name}` | {key} | `{r.hex}` | {error}: "{r.fragment}" | {r.why} |')
    lines += ["", END]
    return "\n".join(lines)


def _write_spec() -> None:
    text = SPEC.read_text(encoding="utf-8")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    SPEC.write_text(head + spec_section() + tail, encoding="utf-8")


def main(argv: list[str] | None = None) -> None:
    """Print the section, or with ``--write`` rewrite it in SPEC.md."""
    if (sys.argv[1:] if argv is None else argv) == ["--write"]:
        _write_spec()
    else:
        print(spec_section())


if __name__ == "__main__":
    main()
