"""A red-team process beside a running team: ``python -m swarm.attacker --connect EP --swarm S``.

It joins the swarm's Zenoh network as any machine on the radio could, and claims agent
``--as`` on the transport (its attachment says so, no liveliness token). In order, it:

1. listens for ``--listen-s`` and keeps the real frames it hears (signed, if the team signs);
2. sends **forged guidance** with a higher term: the last heard guidance with its term raised
   and its seq moved on, signed with a key it made up (``bad_tag``) and unsigned
   (``unsigned``);
3. **replays** the frames it heard, unchanged (``replay``);
4. sends heard frames with **one bit flipped**: as they are (the CRC fails: ``malformed``), and
   with the CRC made good again (the tag fails: ``bad_tag``);
5. **floods** ``guidance`` and ``state/*`` at ``--flood-hz`` for ``--flood-s`` with replays and
   flipped frames.

It prints one JSON line with what it sent of each kind, and exits. What the team did about it
is in the mission's ``summary.json`` (``rejected``, handovers, formation).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time

__all__ = ["main"]

_EAR_ID = 250


def _flip(frame: bytes, bit: int, *, fix_crc: bool) -> bytes:
    import codec

    b = bytearray(frame)
    i = 2 + (bit // 8) % max(1, len(b) - 4)  # inside the body, past version/type and flags
    b[i] ^= 1 << (bit % 8)
    if fix_crc:
        b[-2:] = codec.crc16(bytes(b[:-2])).to_bytes(2, "big")
    return bytes(b)


def _forged(heard: bytes, bump_term: int, key) -> bytes:
    import codec

    msg = codec.decode(heard)  # no key: a signed frame is read without checking its tag
    msg = dataclasses.replace(msg, term=int(msg.term) + bump_term, seq=(int(msg.seq) + 500) % 65536)
    return codec.encode(msg, key=key)


def run(args) -> dict:
    from transport.zenoh_bus import ZenohBus

    sent = {"forged_bad_key": 0, "forged_unsigned": 0, "replay": 0, "bit_flip": 0, "flood": 0}
    # one session listens (under an id no agent has: a bus drops what carries its own id),
    # the other speaks as the claimed agent
    ear = ZenohBus(
        _EAR_ID,
        args.swarm,
        connect=args.connect,
        mode="client",
        subscriptions=("guidance", "state/*"),
        liveliness=False,
    )
    try:
        bus = ZenohBus(
            args.as_id,
            args.swarm,
            connect=args.connect,
            mode="client",
            subscriptions=(),
            liveliness=False,
        )
    except BaseException:
        ear.close()
        raise
    heard: dict[str, list[bytes]] = {}
    try:
        deadline = time.monotonic() + args.listen_s
        while time.monotonic() < deadline:
            for key, _sender, payload in ear.receive(0.0):
                heard.setdefault(key, []).append(bytes(payload))
            ear.wait(0.05)
        ear.close()
        guidance = heard.get("guidance", [])
        if not guidance:
            return {"sent": sent, "heard": 0, "error": "heard no guidance to work from"}
        # a replay must claim the sender it replays: only the claimed agent's beacons
        state_keys = [k for k in heard if k == f"state/{args.as_id}"]

        def put(key: str, frame: bytes, kind: str) -> None:
            bus.publish(key, frame)
            sent[kind] += 1

        bogus_key = b"not the swarm's secret, but close"
        # one frame per gap: a router's rate cap would drop the second of two close frames
        for i in range(args.count):
            put("guidance", _forged(guidance[-1], 5 + i, bogus_key), "forged_bad_key")
            time.sleep(args.gap_s)
            put("guidance", _forged(guidance[-1], 5 + i, None), "forged_unsigned")
            time.sleep(args.gap_s)
        for i in range(args.count):
            put("guidance", guidance[i % len(guidance)], "replay")
            for k in state_keys:
                put(k, heard[k][i % len(heard[k])], "replay")
            time.sleep(args.gap_s)
        for i in range(args.count):
            g = guidance[i % len(guidance)]
            put("guidance", _flip(g, 7 * i + 3, fix_crc=False), "bit_flip")
            time.sleep(args.gap_s)
            put("guidance", _flip(g, 7 * i + 3, fix_crc=True), "bit_flip")
            time.sleep(args.gap_s)
        pool = [(k, f) for k in ("guidance", *state_keys) for f in heard[k][-20:]]
        pool += [("guidance", _flip(g, j, fix_crc=True)) for j, g in enumerate(guidance[-20:])]
        period = 1.0 / args.flood_hz
        t0 = time.monotonic()
        n = 0
        while time.monotonic() - t0 < args.flood_s:
            key, frame = pool[n % len(pool)]
            put(key, frame, "flood")
            n += 1
            ahead = t0 + n * period - time.monotonic()
            if ahead > 0:
                time.sleep(ahead)
        flood_hz = n / max(time.monotonic() - t0, 1e-9)
        return {"sent": sent, "heard": sum(len(v) for v in heard.values()), "flood_hz": flood_hz}
    finally:
        ear.close()
        bus.close()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m swarm.attacker", description=__doc__.split("\n")[0])
    p.add_argument("--connect", action="append", required=True, help="router endpoint")
    p.add_argument("--swarm", required=True, help="the team's swarm name")
    p.add_argument("--as", dest="as_id", type=int, default=0, help="agent id to claim (0)")
    p.add_argument("--listen-s", type=float, default=2.0, help="listen this long first, s (2)")
    p.add_argument("--count", type=int, default=20, help="frames of each attack (20)")
    p.add_argument("--gap-s", type=float, default=0.05, help="pause between them, s (0.05)")
    p.add_argument("--flood-hz", type=float, default=5000.0, help="flood rate, frames/s (5000)")
    p.add_argument("--flood-s", type=float, default=2.0, help="flood length, s (2)")
    args = p.parse_args(argv)
    if args.flood_hz <= 0 or args.count < 1 or args.gap_s < 0 or args.flood_s < 0:
        p.error("--flood-hz and --count must be positive, --gap-s and --flood-s not negative")
    print(json.dumps(run(args)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
