"""Scenarios as data: named, documented presets of every world and sensor knob.

A :class:`Scenario` is a frozen dataclass; :func:`scenario` returns a preset with overrides
(``scenario("smoke", smoke_density=0.9)``), and :func:`parse_override` turns the CLI's
``--set key=value`` text into a typed override. Every knob is documented in the field comment
next to it; the presets in :data:`SCENARIOS` are one line each.

Units: metres, seconds, kelvin, degrees where the name says ``_deg``. Directions are ENU,
counter-clockwise from east. Mission time ``t = 0`` is the mission epoch; the fire was ignited
``preburn_s`` before it.

The ``"randomised"`` preset draws its knobs per seed (``scenario("randomised", seed=7)``; see
:data:`RANDOMISED_DRAWS`): the sensors' and the fire's look vary the way real ones do, so that
perception is not tuned to one renderer's look. Every other preset ignores the seed.
"""

from __future__ import annotations

import dataclasses
import json
import math
import types
import typing
from dataclasses import dataclass

__all__ = [
    "CHAR_LEVEL_NOMINAL",
    "RANDOMISED_DRAWS",
    "SCENARIOS",
    "SCENARIO_DOCS",
    "SEEDED_PRESETS",
    "Scenario",
    "ScenarioError",
    "draw_knobs",
    "length_to_breadth",
    "parse_override",
    "scenario",
]


#: Mean grey level of today's char (``0.16 * vegetation + 18`` over the nominal field mix,
#: whose vegetation averages a grey of about 140): the default of ``char_level``.
CHAR_LEVEL_NOMINAL = 40.0


class ScenarioError(ValueError):
    """An unknown scenario name or knob, or a knob value that makes no sense."""


def _within(value: typing.Any, lo: float, hi: float) -> bool:
    """True for a real number in ``[lo, hi]`` (NaN and non-numbers are not)."""
    try:
        return lo <= float(value) <= hi
    except (TypeError, ValueError):
        return False


def _optional_within(value: typing.Any, lo: float, hi: float) -> bool:
    """True for None or a real number in ``[lo, hi]``."""
    return value is None or _within(value, lo, hi)


def length_to_breadth(wind_mps: float) -> float:
    """Anderson (1983) fire-ellipse length-to-breadth ratio, as BehavePlus uses it, in [1, 8]."""
    u = max(0.0, float(wind_mps))
    lb = 0.936 * math.exp(0.2566 * u) + 0.461 * math.exp(-0.1548 * u) - 0.397
    return min(8.0, max(1.0, lb))


@dataclass(frozen=True)
class Scenario:
    """Every knob of one simulated mission (world, fire, sensors, navigation, geometry)."""

    name: str = "custom"
    doc: str = ""
    # --- mission geometry -------------------------------------------------------------
    origin_lat_deg: float = 38.7012  # world ENU origin (WGS84), for the ground bridge
    origin_lon_deg: float = 27.9104
    origin_alt_m: float = 240.0  # ellipsoidal height of the ground plane z = 0
    domain_m: float = 2048.0  # square world, centred on the origin
    cell_m: float = 1.0  # fire/fuel raster cell (the appearance raster is twice as fine)
    duration_s: float = 60.0  # suggested mission length
    horizon_s: float = 600.0  # fire is modelled up to this mission time
    leader_alt_m: float = 120.0  # suggested leader camera altitude above ground
    follower_alt_m: float = 100.0  # suggested follower altitude (first follower)
    alt_separation_m: float = 8.0  # suggested extra altitude per further follower
    start_xy_m: tuple[float, float] | None = None  # team start; None = on the t=0 flank
    start_standoff_m: float = 15.0  # default start lies this far outside the t=0 flank
    # --- fire ---------------------------------------------------------------------------
    preburn_s: float = 240.0  # how long the fire has burned at mission t = 0
    wind_mps: float = 3.0  # mid-flame wind speed (sets the ellipse shape and head rate)
    wind_to_deg: float = 30.0  # direction the wind blows TOWARDS, CCW from east
    base_ros_mps: float = 0.15  # no-wind rate of spread
    ros_wind_gain: float = 0.25  # head rate gain: head = base + gain * wind (m/s per m/s)
    ignition_xy_m: tuple[float, float] | None = None  # None = centres the t=0 fire on 0,0
    fuel_variation: float = 0.2  # amplitude of smooth fuel-rate noise (0 = none)
    fuel_scale_m: float = 90.0  # correlation length of that noise
    fuel_type_contrast: float = 1.0  # 0 = every field type spreads alike; 1 = nominal
    front_roughness_m: float = 5.0  # front position wiggle (1 sigma), fingers and bays
    roughness_scale_m: float = 35.0  # along-front length scale of those wiggles
    field_size_m: float = 150.0  # mean size of the field patchwork
    road_width_m: float = 7.0  # a straight road across the domain (0 = no road)
    road_ahead_m: float = 140.0  # road crosses the wind axis this far ahead of the t=0 head
    road_angle_deg: float = 20.0  # road direction relative to the cross-wind direction
    road_fuel_mult: float = 0.0  # spread multiplier on the road (0 stops, 0.05 slows)
    spot_count: int = 0  # spot fires started ahead of the head (seeded positions)
    spot_distance_m: float = 120.0  # mean distance of a spot ahead of the head
    spot_window_s: tuple[float, float] = (-150.0, 20.0)  # mission times spots ignite within
    residence_s: float = 10.0  # flaming residence time (flame depth = ROS * residence)
    flame_hot_K: float = 1100.0  # temperature at the leading edge of the flames
    flame_cool_K: float = 720.0  # temperature at the trailing edge of the flames
    preheat_K: float = 60.0  # unburned fuel just ahead of the flames is this much warmer
    preheat_tau_s: float = 2.0  # preheating decays this long before arrival (ROS * tau ahead)
    char_residual_K: float = 22.0  # burned ground stays this much above ambient
    cool_tau_s: float = 90.0  # exponential cooling time constant of burned ground
    # --- scene --------------------------------------------------------------------------
    ambient_K: float = 298.0  # mean ground temperature away from the fire
    sun_heating_K: float = 5.0  # terrain/sun-facing slope temperature amplitude
    sun_az_deg: float = 140.0  # sun azimuth, CCW from east (for shading and glare)
    rock_count: int = 900  # warm rocks (thermal distractors) over the domain
    rock_heating_K: float = 14.0  # rock temperature above ambient
    road_heating_K: float = 12.0  # asphalt temperature above ambient
    tree_rows: int = 40  # number of tree rows (hedgerows) along field edges
    texture_contrast: float = 1.0  # colour contrast between fields (texture edges)
    veg_tint: tuple[float, float, float] = (1.0, 1.0, 1.0)  # (b, g, r) gain on vegetation
    texture_scale: float = 1.0  # size of the fine grain, tone patches and crop-row spacing
    # Low sun: tree rows (~8 m) and rocks (~1 m) cast shadows away from the sun, of length
    # height / tan(elevation), and terrain shading deepens as the sun gets lower.
    sun_elev_deg: float | None = None  # sun elevation; None = no cast shadows (today's look)
    char_level: float = CHAR_LEVEL_NOMINAL  # mean grey level of char in the RGB image
    ash_frac: float = 0.0  # fraction of burned-out ground under light grey/white ash patches
    ash_level: float = 175.0  # grey level of ash (brighter than vegetation: the edge flips)
    smoke_density: float = 0.15  # plume optical density scale, 0..1 (0 = no smoke)
    smoke_length_m: float = 250.0  # how far plumes drift downwind before thinning out
    glare: float = 0.0  # strength of a sun glare bloom in the RGB image, 0..1
    # --- thermal camera -----------------------------------------------------------------
    netd_K: float = 0.05  # temporal noise (NETD)
    fpn_K: float = 0.12  # fixed-pattern noise (column/row offsets and pixel offsets)
    psf_sigma_px: float = 1.3  # optics blur (Gaussian PSF sigma in thermal pixels)
    halo_frac: float = 0.04  # hot-gas halo: fraction of fire excess spread around it
    halo_sigma_m: float = 4.0  # spatial scale of the halo
    halo_lean: float = 0.8  # the halo leans this many of its blur sigmas towards halo_dir_deg
    halo_dir_deg: float | None = None  # direction the halo leans towards; None = the wind's
    # Heated ground beyond the front: + ground_heat_K * exp(-d / ground_heat_m) at a distance d
    # outside the burned region, x max(0, 1 + halo_lean * cos(outward - halo direction)).
    ground_heat_K: float = 0.0  # excess temperature of unburned ground at the edge (0 = off)
    ground_heat_m: float = 3.0  # decay length of that heating away from the edge
    # Radiometry: K = counts_gain_K * counts + counts_offset_K (the 16-bit counts saturate).
    counts_gain_K: float = 0.02  # kelvin per count
    counts_offset_K: float = 200.0  # kelvin at zero counts
    radiometric: bool = True  # False: uncalibrated counts (FramePair.counts_to_kelvin is None)
    thermal_max_K: float = 1250.0  # radiometric range limit: hotter scene saturates
    ffc_interval_s: float = 45.0  # mean time between flat-field corrections (0 = never)
    ffc_duration_s: float = 1.0  # the frame freezes for this long at each correction
    ffc_schedule: tuple[tuple[float, float], ...] = ()  # extra corrections: (start_s, end_s)
    # --- RGB camera ---------------------------------------------------------------------
    rgb_exposure: float = 1.0  # gain on the final RGB image (clips at 255)
    rgb_gamma: float = 1.0  # out = 255 * min(1, exposure * in / 255) ** gamma (> 1 darkens)
    rgb_scale: float = 1.0  # RGB resolution / 1280x720 at the same field of view (0.5: 640x360)
    # Boresight error: the actual RGB image is rotated about its centre (CCW as displayed) and
    # shifted from where the calibrated FramePair.thermal_to_rgb says it is.
    reg_shift_rgb_px: tuple[float, float] = (0.0, 0.0)  # (dx, dy) in RGB pixels
    reg_rot_deg: float = 0.0  # rotation about the RGB image centre
    # --- navigation ---------------------------------------------------------------------
    gnss_rate_hz: float = 5.0  # fix rate when nominal
    gnss_sigma_m: float = 1.2  # nominal horizontal noise (1 sigma per axis)
    gnss_degraded_rate_hz: float = 1.0  # fix rate when degraded
    gnss_degraded_sigma_m: float = 3.5  # degraded white noise (1 sigma per axis)
    gnss_multipath_m: float = 6.0  # amplitude of the wandering multipath bias when degraded
    gnss_schedule: tuple[tuple[float, float, str], ...] = ()  # (start_s, end_s, degraded|lost)

    def __post_init__(self) -> None:
        for name, n in (("veg_tint", 3), ("reg_shift_rgb_px", 2)):
            object.__setattr__(self, name, self._float_tuple(name, n))
        checks = [
            ("domain_m", self.domain_m >= 2000.0, ">= 2000"),
            ("cell_m", 0.25 <= self.cell_m <= 1.0, "in [0.25, 1]"),
            ("wind_mps", 0.0 <= self.wind_mps <= 30.0, "in [0, 30]"),
            ("base_ros_mps", self.base_ros_mps > 0.0, "> 0"),
            ("preburn_s", self.preburn_s > 0.0, "> 0"),
            ("residence_s", self.residence_s > 0.0, "> 0"),
            ("cool_tau_s", self.cool_tau_s > 0.0, "> 0"),
            ("preheat_tau_s", 0.0 <= self.preheat_tau_s <= 30.0, "in [0, 30]"),
            ("preheat_K", self.preheat_K >= 0.0, ">= 0"),
            ("smoke_density", 0.0 <= self.smoke_density <= 1.0, "in [0, 1]"),
            ("glare", 0.0 <= self.glare <= 1.0, "in [0, 1]"),
            ("fuel_variation", 0.0 <= self.fuel_variation < 0.9, "in [0, 0.9)"),
            (
                "front_roughness_m",
                0.0 <= self.front_roughness_m <= 0.3 * self.roughness_scale_m,
                "in [0, 0.3 * roughness_scale_m] (so that the front never runs backwards)",
            ),
            ("road_fuel_mult", 0.0 <= self.road_fuel_mult <= 1.0, "in [0, 1]"),
            ("spot_count", 0 <= self.spot_count <= 8, "in [0, 8]"),
            ("thermal_max_K", self.thermal_max_K > self.ambient_K + 20.0, "> ambient + 20"),
            ("leader_alt_m", self.leader_alt_m > 0.0, "> 0"),
            ("horizon_s", self.horizon_s > self.duration_s, "> duration_s"),
            ("texture_contrast", _within(self.texture_contrast, 0.0, 4.0), "in [0, 4]"),
            ("veg_tint", all(_within(v, 0.3, 2.0) for v in self.veg_tint), "each in [0.3, 2]"),
            ("texture_scale", _within(self.texture_scale, 0.25, 4.0), "in [0.25, 4]"),
            ("sun_elev_deg", _optional_within(self.sun_elev_deg, 5.0, 90.0), "none or in [5, 90]"),
            ("char_level", _within(self.char_level, 5.0, 120.0), "in [5, 120]"),
            ("ash_frac", _within(self.ash_frac, 0.0, 1.0), "in [0, 1]"),
            ("ash_level", _within(self.ash_level, 60.0, 255.0), "in [60, 255]"),
            ("netd_K", _within(self.netd_K, 0.0, 1.0), "in [0, 1]"),
            ("fpn_K", _within(self.fpn_K, 0.0, 2.0), "in [0, 2]"),
            ("psf_sigma_px", _within(self.psf_sigma_px, 0.0, 5.0), "in [0, 5]"),
            ("halo_frac", _within(self.halo_frac, 0.0, 0.5), "in [0, 0.5]"),
            ("halo_sigma_m", _within(self.halo_sigma_m, 0.5, 30.0), "in [0.5, 30]"),
            ("halo_lean", _within(self.halo_lean, 0.0, 2.0), "in [0, 2]"),
            (
                "halo_dir_deg",
                _optional_within(self.halo_dir_deg, -360.0, 360.0),
                "none or in [-360, 360]",
            ),
            ("ground_heat_K", _within(self.ground_heat_K, 0.0, 100.0), "in [0, 100]"),
            ("ground_heat_m", _within(self.ground_heat_m, 0.5, 30.0), "in [0.5, 30]"),
            ("counts_gain_K", _within(self.counts_gain_K, 0.005, 0.1), "in [0.005, 0.1]"),
            (
                "counts_offset_K",
                _within(self.counts_offset_K, 0.0, self.ambient_K - 40.0),
                "in [0, ambient_K - 40] (so that the ground's counts stay positive)",
            ),
            ("radiometric", isinstance(self.radiometric, bool), "True or False"),
            ("rgb_exposure", _within(self.rgb_exposure, 0.2, 4.0), "in [0.2, 4]"),
            ("rgb_gamma", _within(self.rgb_gamma, 0.3, 3.0), "in [0.3, 3]"),
            ("rgb_scale", _within(self.rgb_scale, 0.25, 2.0), "in [0.25, 2]"),
            (
                "reg_shift_rgb_px",
                all(_within(v, -64.0, 64.0) for v in self.reg_shift_rgb_px),
                "each in [-64, 64]",
            ),
            ("reg_rot_deg", _within(self.reg_rot_deg, -10.0, 10.0), "in [-10, 10]"),
        ]
        for name, ok, what in checks:
            if not ok:
                raise ScenarioError(
                    f"scenario {self.name!r}: knob {name}={getattr(self, name)!r} must be {what}"
                )
        for i, item in enumerate(self.gnss_schedule):
            if len(item) != 3 or item[2] not in ("degraded", "lost") or not item[0] < item[1]:
                raise ScenarioError(
                    f"scenario {self.name!r}: gnss_schedule[{i}]={item!r} must be "
                    "(start_s, end_s, 'degraded'|'lost') with start_s < end_s"
                )
        for i, item in enumerate(self.ffc_schedule):
            if len(item) != 2 or not float(item[0]) < float(item[1]):
                raise ScenarioError(
                    f"scenario {self.name!r}: ffc_schedule[{i}]={item!r} must be "
                    "(start_s, end_s) with start_s < end_s"
                )

    def _float_tuple(self, name: str, n: int) -> tuple[float, ...]:
        """Knob ``name`` as a tuple of ``n`` floats (a list from JSON is accepted)."""
        value = getattr(self, name)
        try:
            out = tuple(float(v) for v in value)
        except (TypeError, ValueError):
            out = ()
        if len(out) != n:
            raise ScenarioError(
                f"scenario {self.name!r}: knob {name}={value!r} must be {n} numbers"
            )
        return out

    # --- derived fire geometry (uniform fuel) ------------------------------------------
    @property
    def wind_dir_rad(self) -> float:
        """Direction the wind blows towards, radians CCW from east."""
        return math.radians(self.wind_to_deg)

    @property
    def head_ros_mps(self) -> float:
        """Head rate of spread in uniform nominal fuel."""
        return self.base_ros_mps + self.ros_wind_gain * self.wind_mps

    @property
    def length_to_breadth(self) -> float:
        """Fire-ellipse length-to-breadth ratio for this wind."""
        return length_to_breadth(self.wind_mps)

    @property
    def eccentricity(self) -> float:
        """Fire-ellipse eccentricity; the ignition sits at the rear focus."""
        lb = self.length_to_breadth
        return math.sqrt(max(0.0, 1.0 - 1.0 / (lb * lb)))

    @property
    def back_ros_mps(self) -> float:
        """Backing rate of spread, ``head (1 - e) / (1 + e)``."""
        e = self.eccentricity
        return self.head_ros_mps * (1.0 - e) / (1.0 + e)

    @property
    def ignition_point_m(self) -> tuple[float, float]:
        """Main ignition point; by default the t = 0 uniform-fuel ellipse is centred on 0,0."""
        if self.ignition_xy_m is not None:
            return (float(self.ignition_xy_m[0]), float(self.ignition_xy_m[1]))
        half = 0.5 * (self.head_ros_mps - self.back_ros_mps) * self.preburn_s
        return (-half * math.cos(self.wind_dir_rad), -half * math.sin(self.wind_dir_rad))

    def ellipse_m(self, burn_s: float) -> tuple[float, float, float, float, float]:
        """Analytic uniform-fuel fire ellipse after burning ``burn_s`` seconds.

        Returns ``(cx_m, cy_m, a_m, b_m, angle_rad)``: centre, semi-major and semi-minor
        axes, major-axis direction (the wind direction).
        """
        e = self.eccentricity
        a = self.head_ros_mps * max(0.0, burn_s) / (1.0 + e)
        b = a * math.sqrt(1.0 - e * e)
        ix, iy = self.ignition_point_m
        th = self.wind_dir_rad
        return (ix + a * e * math.cos(th), iy + a * e * math.sin(th), a, b, th)

    @property
    def team_start_xy_m(self) -> tuple[float, float]:
        """Suggested team start: ``start_xy_m`` or just outside the t = 0 left flank."""
        if self.start_xy_m is not None:
            return (float(self.start_xy_m[0]), float(self.start_xy_m[1]))
        cx, cy, _a, b, th = self.ellipse_m(self.preburn_s)
        d = b + self.start_standoff_m
        return (cx - d * math.sin(th), cy + d * math.cos(th))

    @property
    def head_xy_m(self) -> tuple[float, float]:
        """Uniform-fuel head of the main fire at mission t = 0."""
        ix, iy = self.ignition_point_m
        d = self.head_ros_mps * self.preburn_s
        return (ix + d * math.cos(self.wind_dir_rad), iy + d * math.sin(self.wind_dir_rad))

    def gnss_status_name(self, t_s: float) -> str:
        """'nominal', 'degraded' or 'lost' at mission time ``t_s`` (lost wins over degraded)."""
        status = "nominal"
        for start, end, kind in self.gnss_schedule:
            if start <= t_s < end:
                if kind == "lost":
                    return "lost"
                status = "degraded"
        return status

    def as_dict(self) -> dict[str, typing.Any]:
        """Plain-JSON view of every knob (tuples become lists)."""
        return json.loads(json.dumps(dataclasses.asdict(self)))


_PRESETS: dict[str, tuple[str, dict[str, typing.Any]]] = {
    "calm": ("light wind, gentle near-circular front, thin smoke", dict(wind_mps=1.5)),
    "wind-driven": (
        "6 m/s wind: elongated ellipse, fast head (~1.7 m/s) heading for the road",
        dict(wind_mps=6.0, preburn_s=200.0, smoke_density=0.25, road_ahead_m=110.0),
    ),
    "smoke": (
        "plumes drift downwind and thicken over the head of the front; along the flank (the "
        "team start) they haze the burned side. RGB contrast drops; thermal sees through",
        dict(wind_mps=4.0, smoke_density=0.8, smoke_length_m=350.0),
    ),
    "saturation": (
        "the thermal range limit sits below flame temperature: the front clips flat",
        dict(wind_mps=3.0, thermal_max_K=640.0, flame_hot_K=1150.0),
    ),
    "spot-fires": (
        "embers start separate fronts ahead of the head, across the road",
        dict(wind_mps=5.0, spot_count=3, spot_distance_m=110.0, road_ahead_m=60.0),
    ),
    "gps-outage": (
        "GNSS degrades (multipath) at 10 s, is lost 20-40 s, degraded until 48 s",
        dict(
            wind_mps=3.0,
            gnss_schedule=(
                (10.0, 20.0, "degraded"),
                (20.0, 40.0, "lost"),
                (40.0, 48.0, "degraded"),
            ),
        ),
    ),
    "texture": (
        "strong non-fire edges: contrasting fields, many rocks and tree rows, glare",
        dict(
            wind_mps=2.5,
            texture_contrast=2.2,
            rock_count=4000,
            tree_rows=140,
            field_size_m=70.0,
            glare=0.5,
        ),
    ),
    "randomised": (
        "the look of real sensors and fires varies: every appearance knob (wind, halo, heated "
        "ground, optics, noise, radiometry, char and ash, vegetation, sun and shadows, exposure, "
        "registration, resolution, smoke) is drawn per seed, see RANDOMISED_DRAWS",
        {},
    ),
}

#: The knob draws of the ``"randomised"`` preset, in draw order (appending a draw keeps the
#: earlier ones): ``(knob, kind, arguments)``. Kinds: ``uniform (lo, hi)``; ``log-uniform
#: (lo, hi)``; ``around (knob, half_width_deg)``, a direction within that many degrees of a
#: knob drawn before; ``choice (options...)``; ``bernoulli (p,)``, True with probability p;
#: ``uniform-each (lo, hi, n)``, a tuple of n; ``rgb-px-each (lo, hi, n)``, the same in RGB
#: pixels of a 1280-wide camera, scaled by the drawn ``rgb_scale``. Every other knob keeps its
#: default; overrides apply on top of the draws.
RANDOMISED_DRAWS: tuple[tuple[str, str, tuple[typing.Any, ...]], ...] = (
    ("wind_mps", "uniform", (1.0, 6.0)),
    ("wind_to_deg", "uniform", (0.0, 360.0)),
    ("halo_frac", "uniform", (0.0, 0.18)),
    ("halo_sigma_m", "uniform", (2.0, 10.0)),
    ("halo_lean", "uniform", (0.0, 1.5)),
    ("halo_dir_deg", "around", ("wind_to_deg", 40.0)),
    ("ground_heat_K", "uniform", (0.0, 25.0)),
    ("ground_heat_m", "uniform", (1.0, 6.0)),
    ("psf_sigma_px", "uniform", (0.7, 2.2)),
    ("netd_K", "uniform", (0.03, 0.15)),
    ("counts_gain_K", "uniform", (0.01, 0.04)),
    ("counts_offset_K", "uniform", (150.0, 250.0)),
    ("radiometric", "bernoulli", (0.7,)),
    ("char_level", "uniform", (12.0, 60.0)),
    ("ash_frac", "uniform", (0.0, 0.35)),
    ("veg_tint", "uniform-each", (0.75, 1.25, 3)),
    ("texture_scale", "log-uniform", (0.5, 2.0)),
    ("texture_contrast", "uniform", (0.6, 1.8)),
    ("sun_elev_deg", "uniform", (12.0, 70.0)),
    ("sun_az_deg", "uniform", (0.0, 360.0)),
    ("rgb_exposure", "log-uniform", (0.7, 1.35)),
    ("rgb_gamma", "log-uniform", (0.8, 1.25)),
    ("rgb_scale", "choice", (0.75, 1.0, 1.5)),
    ("reg_shift_rgb_px", "rgb-px-each", (-4.0, 4.0, 2)),
    ("reg_rot_deg", "uniform", (-0.35, 0.35)),
    ("smoke_density", "uniform", (0.0, 0.6)),
)

#: Presets whose knobs are drawn per seed, with the draws and the constant of their stream.
_DRAWN: dict[str, tuple[tuple[tuple[str, str, tuple[typing.Any, ...]], ...], int]] = {
    "randomised": (RANDOMISED_DRAWS, 0x5CE7A410),
}

#: Names of the presets, in documentation order.
SCENARIOS: tuple[str, ...] = tuple(_PRESETS)

#: Presets whose knobs are drawn per seed (``scenario(name, seed=...)``).
SEEDED_PRESETS: tuple[str, ...] = tuple(_DRAWN)

#: One-line documentation of each preset.
SCENARIO_DOCS: dict[str, str] = {name: doc for name, (doc, _kw) in _PRESETS.items()}

_FIELDS = {f.name: f for f in dataclasses.fields(Scenario)}


def draw_knobs(
    draws: tuple[tuple[str, str, tuple[typing.Any, ...]], ...], seed: int | None, stream: int
) -> dict[str, typing.Any]:
    """Knob values drawn from ``numpy.random.default_rng([seed, stream])`` (seed None = 0).

    Floats are rounded to 4 decimals, so that a drawn scenario prints readably.
    """
    import numpy as np  # here: importing the presets stays cheap

    rng = np.random.default_rng([int(seed or 0) % 2**64, stream])
    out: dict[str, typing.Any] = {}
    for knob, kind, args in draws:
        if kind == "uniform":
            value: typing.Any = round(float(rng.uniform(args[0], args[1])), 4)
        elif kind == "log-uniform":
            value = round(math.exp(rng.uniform(math.log(args[0]), math.log(args[1]))), 4)
        elif kind == "around":
            value = round((out[args[0]] + float(rng.uniform(-args[1], args[1]))) % 360.0, 4)
        elif kind == "choice":
            value = args[int(rng.integers(len(args)))]
        elif kind == "bernoulli":
            value = bool(rng.random() < args[0])
        elif kind in ("uniform-each", "rgb-px-each"):
            lo, hi, n = args
            scale = out.get("rgb_scale", 1.0) if kind == "rgb-px-each" else 1.0
            value = tuple(round(float(v) * scale, 4) for v in rng.uniform(lo, hi, n))
        else:  # pragma: no cover - the draw tables are ours
            raise ScenarioError(f"unknown draw kind {kind!r} for knob {knob!r}")
        out[knob] = value
    return out


def scenario(name: str, *, seed: int | None = None, **overrides: typing.Any) -> Scenario:
    """Return preset ``name`` with knob overrides applied.

    ``seed`` matters only for presets whose knobs are drawn per seed (``"randomised"``, see
    :data:`RANDOMISED_DRAWS`; None draws as seed 0): overrides apply on top of the draws. Pass
    the world's seed, so that one seed names one world and one look.

    Raises
    ------
    ScenarioError
        For an unknown name or knob, or a value a knob rejects.
    """
    if name not in _PRESETS:
        raise ScenarioError(f"unknown scenario {name!r}; choose one of {', '.join(SCENARIOS)}")
    doc, kw = _PRESETS[name]
    for key in overrides:
        if key not in _FIELDS or key in ("name", "doc"):
            raise ScenarioError(f"scenario {name!r}: unknown knob {key!r}")
    if name in _DRAWN:
        draws, stream = _DRAWN[name]
        kw = {**kw, **draw_knobs(draws, seed, stream)}
    params = {**kw, **overrides}
    try:
        return Scenario(name=name, doc=doc, **params)
    except TypeError as exc:  # pragma: no cover - guarded by the knob check above
        raise ScenarioError(f"scenario {name!r}: {exc}") from exc


def _tuplify(value: typing.Any) -> typing.Any:
    if isinstance(value, list):
        return tuple(_tuplify(v) for v in value)
    return value


def _knob_types(key: str) -> tuple[type, ...]:
    """The types a knob's annotation allows, None left out (``float | None`` -> (float,))."""
    hint = typing.get_type_hints(Scenario)[key]
    union = typing.get_origin(hint) in (typing.Union, types.UnionType)
    kinds = [a for a in typing.get_args(hint) if a is not type(None)] if union else [hint]
    return tuple(typing.get_origin(k) or k for k in kinds)


def parse_override(text: str) -> tuple[str, typing.Any]:
    """Parse ``key=value`` (the CLI's ``--set``) into a typed ``(knob, value)`` pair.

    Numbers, booleans and strings follow the knob's type; tuples are given as JSON lists
    (``gnss_schedule=[[10,20,"lost"]]``, ``start_xy_m=[30,40]``, ``veg_tint=[1.1,1,0.9]``)
    and ``none`` clears an optional knob (``sun_elev_deg=none``).
    """
    key, sep, raw = text.partition("=")
    key, raw = key.strip(), raw.strip()
    if not sep or not key:
        raise ScenarioError(f"override {text!r} must look like knob=value")
    if key not in _FIELDS or key in ("name", "doc"):
        raise ScenarioError(f"unknown knob {key!r} in override {text!r}")
    optional = type(None) in typing.get_args(typing.get_type_hints(Scenario)[key])
    kind = _knob_types(key)[0]
    if raw.lower() == "none":
        if not optional:
            raise ScenarioError(f"knob {key!r} cannot be none")
        return key, None
    try:
        if kind is bool:
            if raw.lower() not in ("true", "false", "1", "0"):
                raise ValueError(raw)
            return key, raw.lower() in ("true", "1")
        if kind is int:
            return key, int(raw)
        if kind is float:
            return key, float(raw)
        if kind is str:
            return key, raw
        return key, _tuplify(json.loads(raw))
    except (ValueError, json.JSONDecodeError) as exc:
        raise ScenarioError(f"bad value {raw!r} for knob {key!r}") from exc
