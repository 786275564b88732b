"""Rendering is pinned to the pixel: frames hash to the values recorded with the renderer.

The digests pin the renderer of the frame-rendering speed-up (issue 13, part 3), which changed
pixels on purpose: the arrival time warped at half (thermal) and a quarter (RGB) of the
resolution and enlarged, the RGB colour (magnified at least 3 times) and the thermal ambient
code (at least 2.5 times) at half resolution, the halo blurred at an eighth, the smoke plume
kept per burning set and its texture warped from a periodic tile (the digests before, from
commit ab194a9, pinned the full-resolution renderer). Any change of the renderer that alters
a single pixel or truth bit fails here; a deliberate change of the look must update them in
its commit and say why.

The cases cover every rendering branch: nadir (affine warps) and pitched (perspective warps)
poses, smoke, spot fires, and every look knob at once (ash, heated ground, tone curve, glare,
boresight error, a scaled RGB camera, dense smoke), plus a randomised look. Each case renders a
previous frame first, so state a rig keeps between frames (reused buffers) cannot leak.
"""

from __future__ import annotations

import hashlib
import math

import numpy as np
import pytest

import sim
from pipeline.camera import CameraPose

#: Every look knob away from its default at once.
LOOK = {
    "ash_frac": 0.3,
    "ground_heat_K": 25.0,
    "rgb_exposure": 1.15,
    "rgb_gamma": 1.1,
    "glare": 0.35,
    "reg_shift_rgb_px": (3.0, -2.0),
    "reg_rot_deg": 0.4,
    "rgb_scale": 0.75,
    "smoke_density": 0.6,
}

#: name -> (preset, knob overrides, seed, t_s, pitch_rad).
CASES = {
    "calm-t0": ("calm", {}, 0, 0.0, -math.pi / 2),
    "calm-pitched-t3": ("calm", {}, 0, 3.0, -1.3),
    "smoke-t2": ("smoke", {}, 0, 2.0, -math.pi / 2),
    "spot-fires-t5": ("spot-fires", {}, 1, 5.0, -math.pi / 2),
    "calm-every-look-knob-t4": ("calm", LOOK, 0, 4.0, -math.pi / 2),
    "calm-every-look-knob-pitched-t9": ("calm", LOOK, 0, 9.0, -1.35),
    "randomised-seed3-t1": ("randomised", {}, 3, 1.0, -math.pi / 2),
}

#: First 16 hex digits of the SHA-256 of each array (recorded with the issue-13 renderer).
GOLDEN = {
    "calm-t0": (
        "673bcec27bef3764",
        "3575b64ad04a5be0",
        "851431811691b343",
        "15e1403dc7a9e9c2",
    ),
    "calm-pitched-t3": (
        "2b07b5765bf12383",
        "f08c0900460aaa37",
        "6374c104ac6a5a42",
        "6365329fb1af71f4",
    ),
    "smoke-t2": (
        "0649b136e789744a",
        "99d2de72b09d022f",
        "55ad60ce2df79b48",
        "62cefeb4ee6926bf",
    ),
    "spot-fires-t5": (
        "8cdf2b55f69132cc",
        "3df1882590bcfc6f",
        "56b807654c97dfa4",
        "794f29cdda9beb03",
    ),
    "calm-every-look-knob-t4": (
        "00fd488d6e281e87",
        "fa1345f4fcf0a820",
        "aefe83533f2ed9ea",
        "ac3acba9e6ba149d",
    ),
    "calm-every-look-knob-pitched-t9": (
        "bb4545e7bb7dc108",
        "0501b2b91ea30bfe",
        "bccdc45bfff2d96c",
        "e51aacb0e4c9d312",
    ),
    "randomised-seed3-t1": (
        "1831ce2f7a96aa2e",
        "0ae383ddac7c9287",
        "fc280e4fd576bf9a",
        "54d77d2af18324fa",
    ),
}

ARRAYS = ("thermal_counts", "rgb", "truth_thermal", "truth_rgb")


def render_case(name: str) -> sim.FramePair:
    """Render the golden case ``name`` (after one previous frame from the same rig)."""
    preset, knobs, seed, t_s, pitch_rad = CASES[name]
    scn = sim.scenario(preset, seed=seed, **knobs)
    rig = sim.SensorRig(sim.World(scn, seed=seed), seed=seed)
    x_m, y_m = scn.team_start_xy_m
    pose = CameraPose(
        x_m, y_m, scn.leader_alt_m, yaw_rad=scn.wind_dir_rad + 0.2, pitch_rad=pitch_rad
    )
    rig.render(pose, t_s - 1 / 9)
    return rig.render(pose, t_s)


def digests(frame: sim.FramePair) -> tuple[str, ...]:
    """First 16 hex digits of the SHA-256 of each of the frame's :data:`ARRAYS`."""
    return tuple(
        hashlib.sha256(np.ascontiguousarray(getattr(frame, a)).tobytes()).hexdigest()[:16]
        for a in ARRAYS
    )


@pytest.mark.parametrize("name", sorted(CASES))
def test_frames_are_bit_identical_to_the_recorded_ones(name):
    got = dict(zip(ARRAYS, digests(render_case(name)), strict=True))
    assert got == dict(zip(ARRAYS, GOLDEN[name], strict=True))


def test_frame_arrays_are_fresh_each_frame():
    """Reused internal buffers never leak into a returned frame."""
    preset, knobs, seed, _t, _p = CASES["calm-every-look-knob-t4"]
    scn = sim.scenario(preset, seed=seed, **knobs)
    rig = sim.SensorRig(sim.World(scn, seed=seed), seed=seed)
    x_m, y_m = scn.team_start_xy_m
    pose = CameraPose(x_m, y_m, scn.leader_alt_m, yaw_rad=scn.wind_dir_rad)
    first = rig.render(pose, 2.0)
    kept = [getattr(first, a).copy() for a in ARRAYS]
    rig.render(CameraPose(x_m + 7.0, y_m, scn.leader_alt_m, yaw_rad=0.4), 3.5)
    for a, before in zip(ARRAYS, kept, strict=True):
        assert np.array_equal(getattr(first, a), before), a
