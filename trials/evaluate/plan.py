"""The evaluation's grid: which cells a size runs, and under which stable keys.

A :class:`Size` says how big each part of the paper's plan is (``tiny`` is for the test
suite, ``quick`` for a laptop, ``full`` for the record); :func:`build_plan` lists the cells,
each a :class:`CellSpec` whose key is made of every parameter (so a resumed run with other
parameters never mistakes one cell for another) and which lists the report sections that read
it. A key holds every argument of its cell (a size's frame count included), and one key
never names two different cells (``build_plan`` refuses). A cell two sections share (the
wind-driven fusion mission is the reference of the ingress, ablation, baseline and
sensitivity tables) is run once.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from sim.scenarios import SCENARIOS

__all__ = ["SIZES", "CellSpec", "Size", "build_plan"]

#: The reference mission of every comparison: the paper's own method in wind.
REFERENCE_SCENARIO = "wind-driven"
#: Pipeline ablations (paper, "Ablations and Comparisons").
ABLATIONS: tuple[str, ...] = ("fusion", "thermal-only", "rgb-only", "fusion-no-rdp")
#: Guidance-level baselines: (label, pipeline mode, leader strategy).
BASELINES: tuple[tuple[str, str, str], ...] = (
    ("proposed (fusion + tangent)", "fusion", "tangent"),
    ("naive follow-edge", "fusion-no-rdp", "naive-edge"),
    ("canny-contours", "canny-contours", "tangent"),
    ("snake", "snake", "tangent"),
    ("grabcut", "grabcut", "tangent"),
    ("plain otsu", "otsu-fill", "tangent"),
)
#: Per-frame modes measured on camera frames (ablations and baselines together).
FRAME_MODES: tuple[str, ...] = (
    "fusion",
    "thermal-only",
    "rgb-only",
    "fusion-no-rdp",
    "canny-contours",
    "snake",
    "grabcut",
    "otsu-fill",
)
#: Frames rendered before the one an RDP sweep simplifies (the pipeline's state settles).
RDP_FRAMES = 2
#: The first seed of perception views (``bench.pipeline_eval.REPORT_SEEDS`` starts here).
FRAME_SEED0 = 1001


@dataclass(frozen=True)
class Size:
    name: str
    agents: int
    duration_s: float
    seeds: int
    scenarios: tuple[str, ...]
    speeds_mps: tuple[float, ...]
    ablations: tuple[str, ...]
    baselines: tuple[str, ...]  # labels of BASELINES
    beacon_hz: tuple[float, ...]
    losses: tuple[tuple[float, float], ...]  # (loss, mean burst; 1 = Bernoulli)
    rdp_ks: tuple[float, ...]
    rdp_altitudes_m: tuple[float, ...]
    smoke_density: tuple[float, ...]
    texture_contrast: tuple[float, ...]
    frames: int
    frame_modes: tuple[str, ...]


_ALL_BASELINES = tuple(b[0] for b in BASELINES)

SIZES: dict[str, Size] = {
    "tiny": Size(
        "tiny",
        agents=2,
        duration_s=4.0,
        seeds=1,
        scenarios=(REFERENCE_SCENARIO,),
        speeds_mps=(10.0,),
        ablations=("fusion",),
        baselines=_ALL_BASELINES[:2],
        beacon_hz=(5.0,),
        losses=((0.0, 1.0),),
        rdp_ks=(1.0, 2.0, 4.0, 8.0),
        rdp_altitudes_m=(80.0,),
        smoke_density=(0.8,),
        texture_contrast=(1.0,),
        frames=3,
        frame_modes=("fusion",),
    ),
    "quick": Size(
        "quick",
        agents=3,
        duration_s=15.0,
        seeds=2,
        scenarios=SCENARIOS,
        speeds_mps=(10.0, 12.5, 15.0),
        ablations=ABLATIONS,
        baselines=_ALL_BASELINES,
        beacon_hz=(2.0, 5.0, 10.0),
        losses=((0.0, 1.0), (0.2, 1.0), (0.2, 3.0)),
        rdp_ks=(0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0),
        rdp_altitudes_m=(60.0, 80.0, 100.0, 120.0),
        smoke_density=(0.0, 0.4, 0.8),
        texture_contrast=(0.6, 1.0, 1.8),
        frames=5,
        frame_modes=FRAME_MODES,
    ),
    "full": Size(
        "full",
        agents=4,
        duration_s=40.0,
        seeds=3,
        scenarios=SCENARIOS,
        speeds_mps=(10.0, 12.5, 15.0),
        ablations=ABLATIONS,
        baselines=_ALL_BASELINES,
        beacon_hz=(2.0, 5.0, 10.0),
        losses=((0.0, 1.0), (0.05, 1.0), (0.1, 1.0), (0.2, 1.0), (0.1, 3.0), (0.2, 3.0)),
        rdp_ks=(0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0),
        rdp_altitudes_m=(60.0, 80.0, 100.0, 120.0),
        smoke_density=(0.0, 0.2, 0.4, 0.6, 0.8),
        texture_contrast=(0.6, 1.0, 1.4, 1.8),
        frames=8,
        frame_modes=FRAME_MODES,
    ),
}


@dataclass
class CellSpec:
    """One cell: ``fn`` names a function of ``trials.evaluate.cells``."""

    key: str
    fn: str
    kwargs: dict
    sections: list[str] = field(default_factory=list)

    @property
    def seed(self) -> int:
        return int(self.kwargs["seed"])


def link_for(loss: float, burst: float) -> str:
    from trials.grid import link_spec_for

    return link_spec_for(loss, burst)


def _g(x: float) -> str:
    return f"{x:g}"


def _mission(size: Size, seed: int, **kw) -> CellSpec:
    kw = {
        "scenario": REFERENCE_SCENARIO,
        "seed": seed,
        "agents": size.agents,
        "duration_s": size.duration_s,
        "v0_mps": 10.0,
        "pipeline_mode": "fusion",
        "link": "none",
        "beacon_hz": 5.0,
        "leader_strategy": "tangent",
        **kw,
    }
    key = (
        f"mission_{kw['scenario']}_{kw['pipeline_mode']}_{kw['leader_strategy']}"
        f"_v{_g(kw['v0_mps'])}_b{_g(kw['beacon_hz'])}_{kw['link']}"
        f"_n{kw['agents']}_d{_g(kw['duration_s'])}_s{seed}"
    )
    return CellSpec(_safe(key), "mission_cell", kw)


def _safe(key: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "-" for c in key)


def build_plan(size: Size, seeds: int | None = None) -> list[CellSpec]:
    """Every cell of ``size`` with ``seeds`` seeds (default: the size's), each key once."""
    n_seeds = size.seeds if seeds is None else int(seeds)
    if n_seeds < 1:
        raise ValueError(f"--seeds {n_seeds}: need at least one seed")
    cells: dict[str, CellSpec] = {}

    def add(spec: CellSpec, section: str) -> None:
        have = cells.setdefault(spec.key, spec)
        if (have.fn, have.kwargs) != (spec.fn, spec.kwargs):
            raise ValueError(f"cell key {spec.key} names two different cells")
        if section not in have.sections:
            have.sections.append(section)

    for seed in range(n_seeds):
        for name in size.scenarios:
            add(_mission(size, seed, scenario=name), "scenarios")
        for v in size.speeds_mps:
            add(_mission(size, seed, v0_mps=v), "ingress")
        for mode in size.ablations:
            add(_mission(size, seed, pipeline_mode=mode), "ablations")
        for label, mode, strategy in BASELINES:
            if label in size.baselines:
                add(_mission(size, seed, pipeline_mode=mode, leader_strategy=strategy), "baselines")
        for rate in size.beacon_hz:
            for loss, burst in size.losses:
                spec = _mission(size, seed, beacon_hz=rate, link=link_for(loss, burst))
                add(spec, "beacon_loss")
        fseed = FRAME_SEED0 + seed
        for mode in size.frame_modes:
            kw = {"scenario": REFERENCE_SCENARIO, "seed": fseed, "mode": mode}
            kw["frames"] = size.frames
            key = _safe(f"frames_{REFERENCE_SCENARIO}_{mode}_f{size.frames}_s{fseed}")
            add(CellSpec(key, "frames_cell", kw), "per_frame")
        for name in size.scenarios:
            kw = {"scenario": name, "seed": fseed, "mode": "fusion", "frames": size.frames}
            key = _safe(f"frames_{name}_fusion_f{size.frames}_s{fseed}")
            add(CellSpec(key, "frames_cell", kw), "budget")
        for dens in size.smoke_density:
            for con in size.texture_contrast:
                over = {"smoke_density": dens, "texture_contrast": con}
                kw = {"scenario": "smoke", "seed": fseed, "mode": "fusion", "frames": size.frames}
                kw["overrides"] = over
                key = f"frames_smoke_fusion_d{_g(dens)}_c{_g(con)}_f{size.frames}_s{fseed}"
                add(CellSpec(_safe(key), "frames_cell", kw), "smoke")
        for alt in size.rdp_altitudes_m:
            kw = {"seed": seed, "altitude_m": alt, "ks": list(size.rdp_ks), "frames": RDP_FRAMES}
            ks = "-".join(_g(k) for k in size.rdp_ks)
            key = _safe(f"rdp_alt{_g(alt)}_k{ks}_f{RDP_FRAMES}_s{seed}")
            add(CellSpec(key, "rdp_cell", kw), "rdp")
    return list(cells.values())
