"""``emberline sim``: look at the proving ground (snapshot), record frame sequences (frames).

``emberline sim snapshot --scenario NAME [--seed S] [--t SECONDS] --out DIR`` writes
``thermal.png`` (false colour with a kelvin colour bar), ``rgb.png``, ``truth.png`` (truth
outline over RGB) and ``world.png`` (top view: fire state, camera footprint, vehicle, legend).

``emberline sim frames --scenario NAME --out DIR --count N`` writes the frame-directory format
that ``emberline perceive`` reads: ``thermal_NNNN.png`` (16-bit counts), ``rgb_NNNN.png``,
``truth_NNNN.png`` (true fire mask) and ``frames.json`` (with the scenario's WGS84 origin).
Camera footprints must stay over the world domain.

``emberline sim scenarios`` lists the presets, what each overrides, and every knob. Every
knob can be overridden with ``--set knob=value`` (repeatable).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys

from sim.options import add_knob_options

__all__ = ["register"]


def _add_common(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--scenario", required=True, help="scenario preset name (see `emberline sim scenarios`)"
    )
    p.add_argument(
        "--seed",
        type=int,
        default=0,
        help="world and sensor seed; also draws the knobs of 'randomised' (default 0)",
    )
    add_knob_options(p, "the world", origin=False)
    p.add_argument("--out", required=True, help="output directory (created if missing)")
    p.add_argument(
        "--alt",
        type=float,
        default=None,
        help="camera altitude above ground, m (default: scenario)",
    )
    p.add_argument(
        "--x", type=float, default=None, help="camera east position, m (default: team start)"
    )
    p.add_argument(
        "--y", type=float, default=None, help="camera north position, m (default: team start)"
    )
    p.add_argument(
        "--yaw-deg",
        type=float,
        default=None,
        help="camera yaw, deg CCW from east (default: wind direction)",
    )
    p.add_argument(
        "--pitch-deg", type=float, default=-90.0, help="camera pitch, deg (-90 = nadir, default)"
    )


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``sim`` command and its subcommands to the ``emberline`` parser."""
    p = subparsers.add_parser(
        "sim", help="the simulated fire world: snapshots, recorded frames, scenarios"
    )
    sub = p.add_subparsers(dest="sim_command", metavar="SUBCOMMAND")
    p.set_defaults(func=lambda _a: (p.print_help(), 2)[1])

    snap = sub.add_parser(
        "snapshot",
        help="write thermal.png, rgb.png, truth.png and world.png for one instant",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description=(
            "Render one instant of a scenario from one camera pose and write to OUT:\n"
            "  thermal.png  the thermal frame in false colour, with a kelvin colour bar\n"
            "  rgb.png      the RGB frame\n"
            "  truth.png    the true fire perimeter drawn over the RGB frame\n"
            "  world.png    top view of the world, north up: fire state, camera footprint,\n"
            "               vehicle and its heading, with a legend\n"
            "The camera defaults to the team start at the scenario's leader altitude, looking\n"
            "down (nadir), yawed along the wind; it must stay over the world.\n\n"
            "example:\n"
            "  emberline sim snapshot --scenario smoke --t 30 --out /tmp/smoke"
        ),
    )
    _add_common(snap)
    snap.add_argument("--t", type=float, default=0.0, help="mission time in seconds (default 0)")
    snap.set_defaults(func=_snapshot)

    fr = sub.add_parser(
        "frames",
        help="record a frame sequence in the `emberline perceive` directory format",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description=(
            "Fly the camera in a straight line along its yaw at --speed-mps and record --count\n"
            "frames at --hz into OUT, in the directory format `emberline perceive` reads:\n"
            "  thermal_NNNN.png  16-bit thermal counts (K = gain*counts + offset)\n"
            "  rgb_NNNN.png      RGB frame\n"
            "  truth_NNNN.png    true fire mask in thermal pixels (0/255)\n"
            "  frames.json       GSD, thermal->RGB homography (as calibrated), counts_to_kelvin\n"
            "                    (unless --set radiometric=false), the WGS84\n"
            "                    origin of the ENU frame, and per frame t_s, files and pose\n"
            "Every camera footprint must stay over the world.\n\n"
            "example:\n"
            "  emberline sim frames --scenario wind-driven --count 20 --out /tmp/wd\n"
            "  emberline perceive /tmp/wd --out /tmp/wd-out"
        ),
    )
    _add_common(fr)
    fr.add_argument("--count", type=int, default=30, help="number of frame pairs (default 30)")
    fr.add_argument(
        "--t0", type=float, default=0.0, help="mission time of the first frame, s (default 0)"
    )
    fr.add_argument(
        "--hz", type=float, default=9.0, help="frame rate, Hz (default 9, the Boson's export rate)"
    )
    fr.add_argument(
        "--speed-mps",
        type=float,
        default=5.0,
        help="camera ground speed along its yaw, m/s (default 5)",
    )
    fr.set_defaults(func=_frames)

    ls = sub.add_parser(
        "scenarios",
        help="list scenario presets and every knob with its default",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description=(
            "Print every scenario preset with its description and the knobs it overrides\n"
            "relative to the defaults, then every knob with its default value. Any knob can\n"
            "be changed for one run with --set KNOB=VALUE on `sim snapshot`, `sim frames`,\n"
            "`swarm`, `agent` and `trials`.\n\n"
            "example:\n"
            "  emberline sim scenarios"
        ),
    )
    ls.set_defaults(func=_scenarios)


def _fail(msg: str) -> int:
    print(f"emberline sim: error: {msg} (see emberline sim --help)", file=sys.stderr)
    return 2


def _setup(args: argparse.Namespace):
    import sim
    from pipeline.camera import CameraPose

    overrides = dict(sim.parse_override(s) for s in args.overrides)
    scn = sim.scenario(args.scenario, seed=args.seed, **overrides)
    x0, y0 = scn.team_start_xy_m
    alt = scn.leader_alt_m if args.alt is None else args.alt
    if not alt > 0:
        raise sim.ScenarioError(f"--alt must be > 0 m, got {alt}")
    yaw = scn.wind_dir_rad if args.yaw_deg is None else math.radians(args.yaw_deg)
    pitch = math.radians(args.pitch_deg)
    if not -math.pi / 2 <= pitch < -math.radians(25):
        raise sim.ScenarioError(f"--pitch-deg must be in [-90, -25), got {args.pitch_deg}")
    pose = CameraPose(
        args.x if args.x is not None else x0, args.y if args.y is not None else y0, alt, yaw, pitch
    )
    world = sim.World(scn, args.seed)
    rig = sim.SensorRig(world, args.seed)
    return scn, world, rig, pose


def world_bounds_m(scn) -> tuple[float, float]:
    """``(lo, hi)`` world ENU bounds of the square domain, m (the same for x and y)."""
    # the fuel raster is a whole number of cells, centred on the origin
    half = 0.5 * round(scn.domain_m / scn.cell_m) * scn.cell_m
    return -half, half


def _check_over_world(scn, rig, poses, args: argparse.Namespace) -> None:
    """Raise ScenarioError when a camera footprint leaves the simulated world."""
    import sim
    from pipeline.camera import CameraError, footprint_m

    lo, hi = world_bounds_m(scn)
    where = f"x and y in [{lo:g}, {hi:g}] m"
    for k, pose in enumerate(poses):
        # the flags name the start position only; later poses follow from the motion
        flag = (
            ""
            if k
            else " ".join(
                f"--{n} {v:g}" for n, v in (("x", args.x), ("y", args.y)) if v is not None
            )
        )
        try:
            fp = footprint_m(rig.rgb, pose)
        except CameraError as exc:
            raise sim.ScenarioError(f"camera pose: {exc}") from exc
        if lo <= fp.min() and fp.max() <= hi:
            continue
        if not (lo <= pose.x_m <= hi and lo <= pose.y_m <= hi):
            what = flag or f"camera at ({pose.x_m:.0f}, {pose.y_m:.0f}) m" + (
                " on the last frame (--count, --hz, --speed-mps)" if k else ""
            )
            raise sim.ScenarioError(f"{what}: the camera must be over the world, {where}")
        raise sim.ScenarioError(
            f"camera at ({pose.x_m:.0f}, {pose.y_m:.0f}) m, {pose.alt_m:g} m up: its footprint "
            f"(x {fp[:, 0].min():.0f}..{fp[:, 0].max():.0f}, y {fp[:, 1].min():.0f}.."
            f"{fp[:, 1].max():.0f} m) leaves the world, {where}"
        )


def _snapshot(args: argparse.Namespace) -> int:
    import sim

    from .views import (
        draw_world_view,
        heading_deg_from_north,
        thermal_with_colour_bar,
        truth_overlay,
    )

    try:
        scn, world, rig, pose = _setup(args)
        _check_over_world(scn, rig, [pose], args)
        os.makedirs(args.out, exist_ok=True)
    except (sim.ScenarioError, ValueError, OSError) as exc:
        return _fail(str(exc))
    import cv2

    frame = rig.render(pose, args.t)
    out = args.out
    cv2.imwrite(os.path.join(out, "thermal.png"), thermal_with_colour_bar(frame))
    cv2.imwrite(os.path.join(out, "rgb.png"), frame.rgb)
    cv2.imwrite(os.path.join(out, "truth.png"), truth_overlay(frame))
    cv2.imwrite(os.path.join(out, "world.png"), draw_world_view(world, [pose], args.t, rig.thermal))
    print(
        f"wrote thermal.png rgb.png truth.png world.png to {out} "
        f"(t={args.t:g} s, gsd={frame.gsd_m:.3f} m, camera heading "
        f"{heading_deg_from_north(pose.yaw_rad):03.0f} deg from north, "
        f"burned {world.burned_area_m2(args.t):.0f} m^2)"
    )
    return 0


def _frames(args: argparse.Namespace) -> int:
    import sim

    if args.count < 1:
        return _fail(f"--count must be >= 1, got {args.count}")
    if not args.hz > 0:
        return _fail(f"--hz must be > 0, got {args.hz}")
    from pipeline.camera import CameraPose

    try:
        scn, _world, rig, pose0 = _setup(args)
        times = [args.t0 + i / args.hz for i in range(args.count)]
        poses = []
        for t in times:
            d = args.speed_mps * (t - args.t0)
            poses.append(
                CameraPose(
                    pose0.x_m + d * math.cos(pose0.yaw_rad),
                    pose0.y_m + d * math.sin(pose0.yaw_rad),
                    pose0.alt_m,
                    pose0.yaw_rad,
                    pose0.pitch_rad,
                )
            )
        # the path is straight: its two ends bound every footprint
        _check_over_world(scn, rig, [poses[0], poses[-1]], args)
        os.makedirs(args.out, exist_ok=True)
    except (sim.ScenarioError, ValueError, OSError) as exc:
        return _fail(str(exc))
    import cv2
    import numpy as np

    frames = []
    for i, (t, pose) in enumerate(zip(times, poses, strict=True)):
        fp = rig.render(pose, t)
        names = {k: f"{k}_{i:04d}.png" for k in ("thermal", "rgb", "truth")}
        cv2.imwrite(os.path.join(args.out, names["thermal"]), fp.thermal_counts)
        cv2.imwrite(os.path.join(args.out, names["rgb"]), fp.rgb)
        cv2.imwrite(os.path.join(args.out, names["truth"]), fp.truth_thermal.astype(np.uint8) * 255)
        frames.append(
            {
                "t_s": round(t, 6),
                "thermal": names["thermal"],
                "rgb": names["rgb"],
                "truth": names["truth"],
                "thermal_frozen": fp.thermal_frozen,
                "pose": {
                    "x_m": pose.x_m,
                    "y_m": pose.y_m,
                    "alt_m": pose.alt_m,
                    "yaw_rad": pose.yaw_rad,
                    "pitch_rad": pose.pitch_rad,
                },
            }
        )
    # absent for an uncalibrated camera (scenario radiometric=false): counts only
    ck = {} if fp.counts_to_kelvin is None else {"counts_to_kelvin": list(fp.counts_to_kelvin)}
    meta = {
        "gsd_m": fp.gsd_m,
        "thermal_to_rgb": fp.thermal_to_rgb.tolist(),
        **ck,
        # WGS84 position of the ENU frame the poses are in (perceive writes GeoJSON from it)
        "origin": {
            "lat_deg": scn.origin_lat_deg,
            "lon_deg": scn.origin_lon_deg,
            "alt_m": scn.origin_alt_m,
        },
        "source": {
            "scenario": scn.name,
            "seed": args.seed,
            "knobs": dict(sim.parse_override(s) for s in args.overrides),
        },
        "frames": frames,
    }
    with open(os.path.join(args.out, "frames.json"), "w") as f:
        json.dump(meta, f, indent=1)
    print(f"wrote {len(frames)} frame pairs and frames.json to {args.out}")
    return 0


def _scenarios(_args: argparse.Namespace) -> int:
    import dataclasses

    import sim

    knobs = [f for f in dataclasses.fields(sim.Scenario) if f.name not in ("name", "doc")]
    for name in sim.SCENARIOS:
        scn = sim.scenario(name)
        print(f"{name:12s} {sim.SCENARIO_DOCS[name]}")
        changed = [
            f"{f.name}={getattr(scn, f.name)!r}" for f in knobs if getattr(scn, f.name) != f.default
        ]
        what = "drawn per --seed (seed 0)" if name in sim.SEEDED_PRESETS else "overrides"
        print(f"{'':12s} {what}: {', '.join(changed) if changed else '(none)'}")
    print("\nknobs (defaults):")
    for f in knobs:
        print(f"  {f.name} = {f.default!r}")
    return 0
