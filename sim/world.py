"""The world: a pure function of (scenario, seed, t).

Construction computes, once per ``(scenario, seed)``, the ground rasters and the fire's
arrival-time raster (1-2.5 s on one core). They are cached on disk under ``$EMBERLINE_CACHE``
(default ``~/.cache/emberline``; ``EMBERLINE_CACHE=""`` disables), keyed by a hash of the knobs
they depend on and :data:`MODEL_VERSION`, written atomically under a file lock so that many
processes starting together share one solve, read back memory-mapped (a few ms, pages shared
between processes), and pruned to the ``$EMBERLINE_CACHE_KEEP`` (default 24) most recent
worlds of about 115 MB each (the ground colour is kept with the ambient code as four channels,
``-bgra.npy``: a world cached before that, with ``-bgr.npy``, is built again once). Every
query at a time ``t`` is then cheap: a cell is *unburned* while ``t < arrival``, *burning*
for ``residence_s`` after arrival and *burned* (cooling exponentially) afterwards. The
evaluation reference is the region ``arrival <= t`` (burning or burned).
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import math
import os
import pathlib
import tempfile
from collections.abc import Iterator

import cv2
import numpy as np

from pipeline.camera import CameraIntrinsics, CameraPose, footprint_m, homography_world_to_pixel

from .fire import NEVER_S, Ignition, arrival_time_s, ignitions
from .landscape import Grid, Landscape, build_landscape
from .scenarios import Scenario, ScenarioError
from .warp import warp_enlarged

__all__ = ["BURNED", "BURNING", "MODEL_VERSION", "UNBURNED", "World"]

#: Bumped whenever the landscape or fire model changes (invalidates the disk cache).
MODEL_VERSION = 6

UNBURNED, BURNING, BURNED = 0, 1, 2

# Knobs that only affect sensors or navigation: changing them must not invalidate the cache.
_SENSOR_KNOBS = frozenset(
    f.name
    for f in dataclasses.fields(Scenario)
    if f.name.startswith(("gnss_", "netd", "fpn", "psf", "halo", "ffc_", "smoke_", "thermal_"))
    or f.name
    in {
        "name",
        "doc",
        "glare",
        "duration_s",
        "leader_alt_m",
        "follower_alt_m",
        "alt_separation_m",
        "start_xy_m",
        "start_standoff_m",
        "residence_s",
        "flame_hot_K",
        "flame_cool_K",
        "char_residual_K",
        "preheat_K",
        "preheat_tau_s",
        "cool_tau_s",
        "origin_lat_deg",
        "origin_lon_deg",
        "origin_alt_m",
        # the thermal and RGB cameras' look, rendered per frame
        "ground_heat_K",
        "ground_heat_m",
        "counts_gain_K",
        "counts_offset_K",
        "radiometric",
        "char_level",
        "ash_frac",
        "ash_level",
        "rgb_exposure",
        "rgb_gamma",
        "rgb_scale",
        "reg_shift_rgb_px",
        "reg_rot_deg",
    }
)

# World knobs added after MODEL_VERSION 6: left out of the key at their default, so that the
# cached worlds of every scenario that does not use them stay valid.
_KEY_OMITTED_AT_DEFAULT = frozenset({"veg_tint", "texture_scale", "sun_elev_deg"})
_DEFAULTS = Scenario().as_dict()


def _cache_dir() -> pathlib.Path | None:
    root = os.environ.get("EMBERLINE_CACHE")
    if root == "":
        return None  # caching disabled
    path = pathlib.Path(root) if root else pathlib.Path.home() / ".cache" / "emberline"
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    return path


def _world_key(scn: Scenario, seed: int) -> str:
    knobs = {
        k: v
        for k, v in scn.as_dict().items()
        if k not in _SENSOR_KNOBS and not (k in _KEY_OMITTED_AT_DEFAULT and v == _DEFAULTS[k])
    }
    text = json.dumps({"v": MODEL_VERSION, "seed": int(seed), "knobs": knobs}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:24]


_CACHE_NAMES = ("fuel", "bgra", "ambient", "arrival")


@contextlib.contextmanager
def _file_lock(path: pathlib.Path) -> Iterator[None]:
    """Exclusive advisory lock (POSIX ``flock``); a no-op where that is unavailable."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - non-POSIX
        yield
        return
    try:
        f = open(path, "a+b")  # noqa: SIM115 - held for the duration of the context
    except OSError:
        yield
        return
    try:
        fcntl.flock(f.fileno(), fcntl.LOCK_EX)
        yield
    finally:
        fcntl.flock(f.fileno(), fcntl.LOCK_UN)
        f.close()


def _prune_cache(root: pathlib.Path, keep_key: str) -> None:
    """Keep the ``EMBERLINE_CACHE_KEEP`` (default 24, about 115 MB each) most recent worlds.

    Deleting a file another process has memory-mapped is safe on POSIX (the data lives
    until it is unmapped).
    """
    try:
        keep = max(1, int(os.environ.get("EMBERLINE_CACHE_KEEP", "24")))
    except ValueError:
        keep = 24
    try:
        stamps: dict[str, float] = {}
        for f in root.glob("*-arrival.npy"):
            stamps[f.name.split("-")[0]] = f.stat().st_mtime
        old = sorted((k for k in stamps if k != keep_key), key=stamps.get, reverse=True)[keep - 1 :]
        for key in old:
            for f in root.glob(f"{key}*"):
                f.unlink(missing_ok=True)
    except OSError:
        pass


def _save_atomic(path: pathlib.Path, arr: np.ndarray) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp.npy")
    try:
        with os.fdopen(fd, "wb") as f:
            np.save(f, arr)
        os.replace(tmp, path)
    except OSError:
        pathlib.Path(tmp).unlink(missing_ok=True)


class World:
    """Fire, ground and smoke of one scenario and seed.

    Parameters
    ----------
    scenario : Scenario
    seed : int
    cache : bool
        Use the on-disk cache (default True; ``EMBERLINE_CACHE=""`` disables it globally).
    """

    def __init__(self, scenario: Scenario, seed: int = 0, *, cache: bool = True) -> None:
        if not isinstance(scenario, Scenario):
            raise ScenarioError(f"World needs a sim.Scenario, got {type(scenario).__name__}")
        self.scenario = scenario
        self.seed = int(seed)
        self.key = _world_key(scenario, self.seed)
        self.cache_hit = False
        land, arrival = self._load(cache)
        self.landscape: Landscape = land
        self.grid: Grid = land.fuel_grid
        #: Arrival time of the fire front, float32 (N, N) mission seconds on :attr:`grid`.
        self.arrival_s: np.ndarray = arrival
        self.ignitions: tuple[Ignition, ...] = ignitions(scenario, self.seed)
        self._raster_to_world = self.grid.pixel_to_world_affine()
        self._smoke = None

    # --- construction ----------------------------------------------------------------
    def _load(self, cache: bool) -> tuple[Landscape, np.ndarray]:
        root = _cache_dir() if cache else None
        if root is None:
            return self._build()
        paths = [root / f"{self.key}-{n}.npy" for n in _CACHE_NAMES]
        hit = self._try_cache(paths)
        if hit is not None:
            return hit
        # One process builds, the others wait for it and then read its files.
        with _file_lock(root / f"{self.key}.lock"):
            hit = self._try_cache(paths)
            if hit is not None:
                return hit
            land, arrival = self._build()
            for p, a in zip(
                paths, (land.fuel_mult, land.bgra, land.ambient_code, arrival), strict=True
            ):
                _save_atomic(p, a)
        _prune_cache(root, keep_key=self.key)
        return land, arrival

    def _build(self) -> tuple[Landscape, np.ndarray]:
        land = build_landscape(self.scenario, self.seed)
        return land, arrival_time_s(land.fuel_mult, land.fuel_grid, self.scenario, self.seed)

    def _try_cache(self, paths: list[pathlib.Path]) -> tuple[Landscape, np.ndarray] | None:
        if not all(p.exists() for p in paths):
            return None
        try:
            # Memory-mapped: processes of one host share the page cache.
            fuel, bgra, amb, arr = (np.load(p, mmap_mode="r") for p in paths)
        except (OSError, ValueError):
            return None
        scn = self.scenario
        n = round(scn.domain_m / scn.cell_m)
        if fuel.shape != (n, n) or bgra.shape != (2 * n, 2 * n, 4) or arr.shape != (n, n):
            return None
        self.cache_hit = True
        with contextlib.suppress(OSError):
            os.utime(paths[-1])  # most recently used, for pruning
        return Landscape(Grid(n, scn.cell_m), Grid(2 * n, scn.cell_m / 2), fuel, bgra, amb), arr

    # --- fire state --------------------------------------------------------------------
    def fire_state(self, t_s: float) -> np.ndarray:
        """Whole-domain fire state at ``t_s``: uint8 (N, N), UNBURNED / BURNING / BURNED."""
        t = np.float32(t_s)
        arr = self.arrival_s
        reached = cv2.compare(arr, float(t), cv2.CMP_LE)  # 255 where arrival <= t
        flaming = cv2.compare(arr, float(t - self.scenario.residence_s), cv2.CMP_GT)
        state = cv2.bitwise_and(reached, BURNED)
        # Burning = reached and still flaming: 2 - 1.
        cv2.subtract(state, cv2.bitwise_and(cv2.bitwise_and(reached, flaming), 1), dst=state)
        return state

    def burned_area_m2(self, t_s: float) -> float:
        """Area of burning or burned ground at ``t_s`` in square metres."""
        return float(np.count_nonzero(self.arrival_s <= t_s)) * self.grid.cell_m**2

    def raster_homography(self, intrinsics: CameraIntrinsics, pose: CameraPose) -> np.ndarray:
        """Homography from fire-raster ``(col, row)`` to camera pixels."""
        return homography_world_to_pixel(intrinsics, pose) @ self._raster_to_world

    def arrival_in_camera(
        self, intrinsics: CameraIntrinsics, pose: CameraPose, *, reduction: int = 1
    ) -> np.ndarray:
        """Arrival time seen by each camera pixel, float32 (H, W) (bilinear, NEVER_S outside).

        ``reduction`` > 1 warps at that fraction of the resolution and enlarges bilinearly
        (``sim.warp.warp_enlarged``), as the sensor rig does for the RGB camera
        (``sim.sensors.RGB_ARRIVAL_REDUCTION``). Raises ``pipeline.camera.CameraError`` when
        the image reaches the horizon.
        """
        footprint_m(intrinsics, pose)  # validates the pose
        h = self.raster_homography(intrinsics, pose)
        size = (intrinsics.width_px, intrinsics.height_px)
        return warp_enlarged(self.arrival_s, h, size, reduction, border_value=NEVER_S)

    def truth_mask(
        self, intrinsics: CameraIntrinsics, pose: CameraPose, t_s: float, *, reduction: int = 1
    ) -> np.ndarray:
        """Burning-or-burned ground in that camera's pixels at ``t_s``, bool (H, W)
        (``reduction`` as in :meth:`arrival_in_camera`)."""
        return self.arrival_in_camera(intrinsics, pose, reduction=reduction) <= np.float32(t_s)

    def truth_mask_world(
        self, t_s: float, bounds_m: tuple[float, float, float, float], cell_m: float
    ) -> np.ndarray:
        """Burning-or-burned ground on a north-up world grid, bool (rows, cols).

        ``bounds_m = (x_min, y_min, x_max, y_max)``; cell ``(r, c)`` is centred at
        ``x = x_min + (c + 0.5) cell_m``, ``y = y_max - (r + 0.5) cell_m``.
        """
        x0, y0, x1, y1 = (float(b) for b in bounds_m)
        if not (x1 > x0 and y1 > y0 and cell_m > 0):
            raise ValueError(f"truth_mask_world: bad bounds_m {bounds_m!r} or cell_m {cell_m!r}")
        cols = math.ceil((x1 - x0) / cell_m)
        rows = math.ceil((y1 - y0) / cell_m)
        # out (c, r) -> world -> raster
        out_to_world = np.array(
            [[cell_m, 0, x0 + 0.5 * cell_m], [0, -cell_m, y1 - 0.5 * cell_m], [0, 0, 1.0]]
        )
        m = np.linalg.inv(self._raster_to_world) @ out_to_world
        arr = cv2.warpAffine(
            self.arrival_s,
            m[:2],
            (cols, rows),
            flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
            borderMode=cv2.BORDER_CONSTANT,
            borderValue=NEVER_S,
        )
        return arr <= np.float32(t_s)

    def truth_polygons_m(self, t_s: float, *, tol_m: float = 0.3) -> list[np.ndarray]:
        """Outer perimeters of burning-or-burned ground at ``t_s``.

        Returns
        -------
        list of ndarray (N, 2) float64
            Closed polygons (first vertex not repeated) in world metres, largest first.
        """
        arr = self.arrival_s
        mask = cv2.compare(arr, float(np.float32(t_s)), cv2.CMP_LE)
        x, y, w, h = cv2.boundingRect(mask)
        if w == 0 or h == 0:
            return []
        # One-cell margin so contours close inside the crop.
        x0, y0 = max(0, x - 1), max(0, y - 1)
        x1, y1 = min(arr.shape[1], x + w + 1), min(arr.shape[0], y + h + 1)
        contours, _ = cv2.findContours(
            np.ascontiguousarray(mask[y0:y1, x0:x1]),
            cv2.RETR_EXTERNAL,
            cv2.CHAIN_APPROX_NONE,
            offset=(x0, y0),
        )
        polys = []
        for c in contours:
            if len(c) < 3:
                continue
            cr = self._refine_to_level(c[:, 0, :], float(t_s))
            cr = cv2.approxPolyDP(cr.astype(np.float32)[:, None, :], tol_m / self.grid.cell_m, True)
            polys.append(self.grid.pixel_to_world(cr[:, 0, :].astype(np.float64)))
        polys.sort(key=lambda p: -abs(_shoelace(p)))
        return polys

    def _refine_to_level(self, cr: np.ndarray, t_s: float) -> np.ndarray:
        """Move boundary cell centres onto the ``arrival == t_s`` level (one Newton step)."""
        arr = self.arrival_s
        n = arr.shape[0]
        c = np.clip(cr[:, 0], 1, n - 2)
        r = np.clip(cr[:, 1], 1, n - 2)
        t0 = arr[r, c].astype(np.float64)
        gx = 0.5 * (arr[r, c + 1].astype(np.float64) - arr[r, c - 1])
        gy = 0.5 * (arr[r + 1, c].astype(np.float64) - arr[r - 1, c])
        g2 = gx * gx + gy * gy
        ok = (g2 > 1e-12) & (np.abs(gx) < 1e3) & (np.abs(gy) < 1e3)  # not next to a barrier
        k = np.where(ok, (t_s - t0) / np.where(ok, g2, 1.0), 0.0)
        step = np.clip(np.column_stack([k * gx, k * gy]), -0.75, 0.75)
        return cr.astype(np.float64) + step

    # --- smoke ---------------------------------------------------------------------------
    def smoke_field(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Plume optical depth on a coarse world grid at ``t_s`` and its raster->world matrix.

        Returns ``(depth float32 (M, M), affine 3x3)``; depth ~1 in a plume core before the
        scenario's ``smoke_density`` scaling.
        """
        if self._smoke is None:
            from .smoke import SmokeModel

            self._smoke = SmokeModel(self.arrival_s, self.grid, self.scenario)
        return self._smoke.field(t_s), self._smoke.raster_to_world


def _shoelace(p: np.ndarray) -> float:
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
