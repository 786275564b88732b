"""Rendering is pinned to the pixel: frames hash to the values recorded before optimisation.

The digests were recorded from the renderer at commit ab194a9 (before the frame-rendering
speed-ups), so any change of the renderer that alters a single pixel or truth bit fails here.
A deliberate change of the look must update them in its own commit and say why.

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

#: First 16 hex digits of the SHA-256 of each array, recorded at commit ab194a9.
GOLDEN = {
    "calm-t0": ("52b086403bb71768", "9b78ac46072c6833", "7b7ccd6b59bc701f", "373a40b3fd985405"),
    "calm-pitched-t3": (
        "5f3b07bfbddde818",
        "18ce24a2894d16c4",
        "5ad6c79b47fcaea0",
        "a1c4aa7c5489d656",
    ),
    "smoke-t2": ("1d09d934f43589d0", "eda089b387addd39", "8122ef67d3f61839", "ec77852f8cf1b3be"),
    "spot-fires-t5": (
        "7864a37c99a99744",
        "5e384a2a03d3f536",
        "8ff79304f95048b0",
        "1c8798f69a848014",
    ),
    "calm-every-look-knob-t4": (
        "1fc1bbf31a684f47",
        "5d25c55377190034",
        "3f8c8ed44c97a44e",
        "ad69556f499c9223",
    ),
    "calm-every-look-knob-pitched-t9": (
        "34b54dc779188e92",
        "d480f6e6a703d8ca",
        "c3ce31571a7f70c3",
        "e562f58d1fdf4da1",
    ),
    "randomised-seed3-t1": (
        "af4809b84e7c02f6",
        "a821e3a54cfb13f3",
        "3802b0831913d2aa",
        "61a8eb690f8f1efa",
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
