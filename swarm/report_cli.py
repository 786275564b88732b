"""``emberline report mission.mcap``: summary.json, events.jsonl, tracks.png and the tables from
a recording alone (``swarm.rebuild``); and the recorder's ``swarm`` options."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from transport.options import OptionError, add_key_file_option, error, key_from_args

__all__ = ["add_record_options", "check_record_options", "register"]

#: The most frames a second the recorder renders (each pair costs ~60 ms of CPU: render,
#: false colour, two JPEGs).
RECORD_FRAMES_HZ_MAX = 10.0


def add_record_options(p: argparse.ArgumentParser) -> None:
    """``--no-record`` and ``--record-frames HZ`` (``emberline swarm``)."""
    p.add_argument(
        "--no-record",
        dest="record",
        action="store_false",
        help="do not write DIR/mission.mcap, the flight recording (for big trial grids)",
    )
    p.add_argument(
        "--record-frames",
        type=float,
        default=0.0,
        metavar="HZ",
        help="also record the leader's thermal and RGB frames (JPEG, rendered at its recorded "
        f"pose) this many times a second, at most {RECORD_FRAMES_HZ_MAX:g} (default: 0, none; "
        "about 78 kB a frame pair, 4.7 MB a minute at 1 Hz)",
    )


def check_record_options(args) -> None:
    """OptionError for a ``--record-frames`` out of range or given with ``--no-record``."""
    hz = args.record_frames
    if not 0.0 <= hz <= RECORD_FRAMES_HZ_MAX:
        raise OptionError(f"--record-frames {hz:g} must be in [0, {RECORD_FRAMES_HZ_MAX:g}] Hz")
    if hz > 0 and not args.record:
        raise OptionError("--record-frames records into mission.mcap: drop --no-record")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "report",
        help="rebuild a mission's summary.json, tracks.png and tables from its mission.mcap",
        description="Read a flight recording (mission.mcap, written by 'emberline swarm' and "
        "'emberline trials') and rebuild from it alone the mission's summary.json, events.jsonl, "
        "tracks.png (and coverage.png), then print the summary table. A recording whose "
        "launcher was killed is read up to its last whole chunk (said on stderr). "
        "Example: emberline report runs/demo/mission.mcap --out runs/demo/report",
    )
    p.add_argument("recording", help="the mission.mcap file")
    p.add_argument(
        "--out",
        default=None,
        metavar="DIR",
        help="where to write the rebuilt files (default: report/ beside the recording)",
    )
    p.add_argument(
        "--radio-hex",
        action="store_true",
        help="instead, print every raw radio frame on the air as one hex line (after a '# t_s "
        "topic' comment line), for 'python -m codec stream -'",
    )
    add_key_file_option(p)
    p.set_defaults(func=_report)


def _report(args) -> int:
    from ground.recording import RecordingError
    from swarm.console import print_summary
    from swarm.options import check_out_dir
    from swarm.rebuild import write_report

    try:
        if not Path(args.recording).is_file():
            raise OptionError(f"{args.recording}: no such file")
        if args.out is not None:
            check_out_dir(args.out)
        key = key_from_args(args)
    except OptionError as exc:
        return error("report", str(exc))
    if args.radio_hex:
        return _radio_hex(args.recording)
    try:
        mission, out = write_report(args.recording, args.out, key=key)
    except RecordingError as exc:
        return error("report", str(exc), see_help=False)
    except KeyError as exc:
        return error(
            "report", f"{args.recording}: the mission metadata lacks {exc}", see_help=False
        )
    if not mission.complete:
        print(
            f"emberline report: {_not_finalised(args.recording)} "
            f"({mission.counts['truth']} truth records)",
            file=sys.stderr,
        )
    print_summary(mission.summary, out)
    return 0


def _radio_hex(path) -> int:
    from ground.recording import RecordingError, mission_s, read_recording

    try:
        rec = read_recording(path, topics=lambda t: t.startswith("/radio/"))
        rec.require_mission()
    except RecordingError as exc:
        return error("report", str(exc), see_help=False)
    if not rec.complete:
        print(f"emberline report: {_not_finalised(path)}", file=sys.stderr)
    for topic, ns, data in rec.messages:
        print(f"# {mission_s(ns, rec.base_ns):.3f} {topic}\n{data.hex()}")
    return 0


def _not_finalised(path) -> str:
    return f"{path} was not finalised (its writer was killed?); read up to its last whole chunk"
