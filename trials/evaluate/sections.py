"""The report's tables, one builder per section, from the cell records (pure functions).

``build_tables(records)`` returns every :class:`~trials.evaluate.tables.Table` by name; a
record is a cell's JSON (``kwargs``, ``sections``, ``status``, ``value``). Sections read only
the cells that list them, so a cell shared by several tables is one run.
"""

from __future__ import annotations

from trials.evaluate import embedded, power
from trials.evaluate.corners import knee_index
from trials.evaluate.plan import BASELINES
from trials.evaluate.tables import Table, aggregate, fmt, metric_columns

__all__ = ["MISSION_METRICS", "build_tables"]

#: The paper's mission metrics, in the order of the metrics table, with their definitions.
MISSION_METRICS: tuple[tuple[str, str], ...] = (
    ("perimeter_iou", "followers' received perimeter vs truth inside the source footprint"),
    ("coverage_iou", "ground station's merged fire map vs truth (intersection-merge)"),
    ("heading_jitter_deg", "mean change of segment heading between received perimeters"),
    ("boundary_jitter_m", "median vertex shift between consecutive received perimeters"),
    ("sd_mean_m", "signed distance of received vertices to the true edge: mean (+ outside)"),
    ("sd_std_m", "signed distance of received vertices to the true edge: spread"),
    ("sd_abs_p95_m", "signed distance of received vertices to the true edge: |d| p95"),
    ("path_per_uav_m", "mean path length flown per UAV"),
    ("path_length_norm", "path per UAV over the true perimeter length at the end"),
    ("leader_speed_mps", "leader's median ground speed over the mission's last two thirds"),
    ("loop_ms_p50", "leader frame-to-publish wall time, median (load on the host inflates it)"),
    ("loop_ms_p95", "leader frame-to-publish wall time, p95 (load on the host inflates it)"),
    ("cpu_pct_per_agent", "CPU time per agent per flown second, in % of one core"),
    ("rss_peak_mb", "peak resident memory of the process flying the whole team, this mission"),
    ("formation_rms_m", "follower offset from its slot, RMS"),
    ("guidance_bytes_p50", "Guidance frame size on air, median"),
)
_QUALITY = ("perimeter_iou", "coverage_iou", "heading_jitter_deg", "sd_std_m", "path_length_norm")


def _section(records: dict, name: str) -> list[dict]:
    return [r for r in records.values() if name in r.get("sections", ())]


def _sort_key(key: tuple) -> tuple:
    """Settings in natural order: numbers by value, names alphabetically."""
    return tuple((0, float(k), "") if isinstance(k, int | float) else (1, 0.0, str(k)) for k in key)


def _grouped(name, title, records, key_cols, group, metrics, note="", order=_sort_key) -> Table:
    cols, pairs = metric_columns(metrics)
    groups = sorted(aggregate(records, group, metrics), key=lambda g: order(g[0]))
    # a figure that some ok cells lack gets its own n column (n counts the ok cells)
    short = [m for m in metrics if any(s[f"{m}_n"] != s["n"] for _k, s in groups)]
    extra = [f"{m}_n" for m in short]
    table = Table(name, title, [*key_cols, "n", "runs", *cols, *extra], note=note)
    table.display = [*key_cols, "n", *pairs, *extra]
    for key, stats in groups:
        table.add({**dict(zip(key_cols, key, strict=True)), **stats})
    return table


def _reference(records: dict) -> list[dict]:
    """The reference missions: the ingress cells at the slowest speed."""
    cells = _section(records, "ingress")
    if not cells:
        return []
    v_min = min(r["kwargs"]["v0_mps"] for r in cells)
    return [r for r in cells if r["kwargs"]["v0_mps"] == v_min]


def metrics_table(records: dict) -> Table:
    ref = _reference(records)
    table = Table("metrics", "The paper's metrics on the reference mission", [])
    table.columns = ["metric", "mean", "ci", "n", "definition"]
    table.display = ["metric", ("mean", "ci"), "n", "definition"]
    table.headers = ["metric", "mean ± CI", "n", "definition"]
    names = [m for m, _ in MISSION_METRICS]
    stats = aggregate(ref, lambda r: (), names)
    s = stats[0][1] if stats else {}
    for m, definition in MISSION_METRICS:
        row = {"metric": m, "mean": s.get(m), "ci": s.get(f"{m}_ci"), "n": s.get(f"{m}_n", 0)}
        table.add({**row, "definition": definition})
    return table


def iou_time_table(records: dict) -> Table:
    rows = []
    for r in _section(records, "scenarios"):
        for t, v in (r.get("value") or {}).get("iou_series", []) if r["status"] == "ok" else []:
            rows.append({"kwargs": r["kwargs"], "status": "ok", "value": {"iou": v}, "t": t})
    table = _grouped(
        "iou_time",
        "IoU over time, per scenario",
        rows,
        ["scenario", "t_s"],
        lambda r: (r["kwargs"]["scenario"], r["t"]),
        ["iou"],
    )
    return table


def power_tables(records: dict) -> tuple[Table, Table, Table]:
    params = Table("power_params", "Power model parameters", ["name", "value", "unit", "source"])
    for p in power.PARAMETERS:
        params.add({"name": p.name, "value": p.value, "unit": p.unit, "source": p.source})
    af = power.Airframe()
    cpu = aggregate(
        _section(records, "ingress"), lambda r: (r["kwargs"]["v0_mps"],), ["cpu_pct_per_agent"]
    )
    table = Table(
        "power",
        "Power, endurance and perimeter covered per charge",
        [
            "speed_mps",
            "cpu_pct_host",
            "soc_cores",
            "rotor_W",
            "compute_W",
            "total_W",
            "compute_share_pct",
            "endurance_min",
            "range_km",
        ],
    )
    for (v,), s in cpu:
        host = s["cpu_pct_per_agent"]
        cores = None if host is None else host / 100.0 * embedded.SCALE_FACTOR
        e = power.endurance(af, float(v), cores or 0.0)
        share = None if cores is None else 100.0 * e["compute_W"] / e["total_W"]
        table.add(
            {"speed_mps": v, "cpu_pct_host": host, "soc_cores": cores, "compute_share_pct": share}
            | e
        )
    hover = power.endurance(af, 0.0, 0.0)
    spec = next(p.value for p in power.PARAMETERS if p.name == "max_hover_min_spec")
    check = Table("power_check", "Model check against the airframe's published hover time", [])
    check.columns = ["quantity", "model", "published", "ratio"]
    check.add(
        {
            "quantity": "hover endurance (min)",
            "model": hover["endurance_min"],
            "published": spec,
            "ratio": hover["endurance_min"] / spec,
        }
    )
    return params, table, check


def baselines_table(records: dict, per_frame: Table) -> Table:
    labels = {(mode, strat): label for label, mode, strat in BASELINES}
    metrics = [
        "path_per_uav_m",
        "path_length_norm",
        "heading_jitter_deg",
        "leader_course_jitter_deg",
        "sd_std_m",
        "coverage_iou",
        "perimeter_iou",
        "formation_rms_m",
    ]
    cost = {s["mode"]: s for s in per_frame.stats}
    table = _grouped(
        "baselines",
        "Guidance-level baselines (a whole team flying on each)",
        _section(records, "baselines"),
        ["baseline", "pipeline_mode"],
        lambda r: (
            labels.get((r["kwargs"]["pipeline_mode"], r["kwargs"]["leader_strategy"]), "?"),
            r["kwargs"]["pipeline_mode"],
        ),
        metrics,
        note="per-frame cost: the pipeline mode's CPU time per frame (per_frame table)",
        order=lambda key: (
            [b[0] for b in BASELINES].index(key[0]) if key[0] in labels.values() else 99
        ),
    )
    table.columns += ["frame_cpu_ms_p50"]
    table.display += ["frame_cpu_ms_p50"]
    for row, s in zip(table.rows, table.stats, strict=True):
        c = cost.get(s["pipeline_mode"], {})
        s["frame_cpu_ms_p50"] = c.get("cpu_ms_p50")
        row.append(fmt(s["frame_cpu_ms_p50"]))
    return table


def rdp_tables(records: dict) -> tuple[Table, Table]:
    rows = []
    for r in _section(records, "rdp"):
        if r["status"] != "ok":
            rows.append({"status": r["status"], "kwargs": r["kwargs"], "k": None})
            continue
        for s in r["value"]["sweep"]:
            value = {**s, "gsd_m": r["value"]["gsd_m"]}
            rows.append({"status": "ok", "kwargs": r["kwargs"], "value": value, "k": s["k"]})
    metrics = ["gsd_m", "vertices", "bytes", "corner_hausdorff_gsd", "corner_hausdorff_m"]
    table = _grouped(
        "rdp",
        "RDP ε = k·GSD × altitude: sparsity against corner preservation",
        [r for r in rows if r["k"] is not None],
        ["altitude_m", "k"],
        lambda r: (r["kwargs"]["altitude_m"], r["k"]),
        metrics,
    )
    knee = Table(
        "rdp_knee",
        "The knee of bytes per message against corner Hausdorff distance, per altitude",
        ["altitude_m", "knee_k", "vertices", "bytes", "corner_hausdorff_gsd"],
    )
    for alt in dict.fromkeys(s["altitude_m"] for s in table.stats):
        curve = sorted((s for s in table.stats if s["altitude_m"] == alt), key=lambda s: s["k"])
        # the trade-off curve the eps_gsd plot draws, in k order: the knee is where fewer
        # bytes start to cost disproportionately more corner error
        i = knee_index(
            [_nan(s["corner_hausdorff_gsd"]) for s in curve], [_nan(s["bytes"]) for s in curve]
        )
        if i is None:  # fewer than three finite points, or a flat axis: no knee to tell
            knee.add({"altitude_m": alt})
            continue
        s = curve[i]
        knee.add({"altitude_m": alt, "knee_k": s["k"], **{k: s[k] for k in knee.columns[2:]}})
    return table, knee


def _nan(x) -> float:
    return float("nan") if x is None else float(x)


def budget_table(records: dict) -> Table:
    """Percentiles over every observed frame of the fusion cells (each cell once)."""
    import numpy as np

    cells = {r["key"]: r for r in _section(records, "budget")}
    cells.update(
        {r["key"]: r for r in _section(records, "per_frame") if r["kwargs"]["mode"] == "fusion"}
    )
    good = [r["value"] for r in cells.values() if r["status"] == "ok" and r.get("value")]
    each = [x for v in good for x in v.get("cpu_ms_each", [])]
    refs = [v["reference_ms"] for v in good if v.get("reference_ms") is not None]
    p50, p95 = (float(np.percentile(each, q)) for q in (50, 95)) if each else (None, None)
    ref = float(np.median(refs)) if refs else None
    table = Table(
        "budget",
        "The embedded budget: per-frame latency on one core, scaled to a Cortex-A76 SoC",
        [
            "platform",
            "factor",
            "frame_ms_p50",
            "frame_ms_p95",
            "target_ms",
            "frames",
            "reference_ms",
        ],
        note=(
            "frames: observed frames pooled over the fusion cells; reference_ms: CPU time of a "
            "fixed workload in the same processes (trials.evaluate.cells.reference_workload_ms), "
            "higher on a busy or slower host"
        ),
    )
    for name, f in (
        ("this host, one core", 1.0),
        ("Cortex-A76 SoC (central factor)", embedded.SCALE_FACTOR),
        ("Cortex-A76 SoC (pessimistic factor)", embedded.SCALE_FACTOR_HIGH),
    ):
        table.add(
            {
                "platform": name,
                "factor": f,
                "frame_ms_p50": None if p50 is None else p50 * f,
                "frame_ms_p95": None if p95 is None else p95 * f,
                "target_ms": embedded.PAPER_LOOP_MS,
                "frames": len(each),
                "reference_ms": ref if f == 1.0 else None,
            }
        )
    return table


def build_tables(records: dict) -> dict[str, Table]:
    """Every table of the report by name (cells.csv and the run table are the CLI's)."""
    t: dict[str, Table] = {}
    t["metrics"] = metrics_table(records)
    t["scenarios"] = _grouped(
        "scenarios",
        "Scenarios (the proposed stack, reference speed)",
        _section(records, "scenarios"),
        ["scenario"],
        lambda r: (r["kwargs"]["scenario"],),
        [*_QUALITY, "formation_rms_m"],
    )
    t["iou_time"] = iou_time_table(records)
    t["ingress"] = _grouped(
        "ingress",
        "Ingress speed",
        _section(records, "ingress"),
        ["speed_mps"],
        lambda r: (r["kwargs"]["v0_mps"],),
        [
            "leader_speed_mps",
            "formation_rms_m",
            "perimeter_iou",
            "coverage_iou",
            "heading_jitter_deg",
            "loop_ms_p95",
        ],
        note="speed_mps is the commanded cruise speed; leader_speed_mps what the leader flew",
    )
    t["power_params"], t["power"], t["power_check"] = power_tables(records)
    t["ablations"] = _grouped(
        "ablations",
        "Ablations in flight (message size and guidance quality)",
        _section(records, "ablations"),
        ["pipeline_mode"],
        lambda r: (r["kwargs"]["pipeline_mode"],),
        [
            "perimeter_iou",
            "guidance_bytes_p50",
            "formation_rms_m",
            "heading_jitter_deg",
            "sd_std_m",
        ],
    )
    t["per_frame"] = _grouped(
        "per_frame",
        "Per-frame perception of every mode (ablations and baselines)",
        _section(records, "per_frame"),
        ["mode"],
        lambda r: (r["kwargs"]["mode"],),
        ["iou", "f1_1gsd", "h95_gsd", "vertices", "cpu_ms_p50", "cpu_ms_p95"],
    )
    t["baselines"] = baselines_table(records, t["per_frame"])
    t["beacon_loss"] = _grouped(
        "beacon_loss",
        "Beacon rate × loss",
        _section(records, "beacon_loss"),
        ["beacon_hz", "link"],
        lambda r: (r["kwargs"]["beacon_hz"], r["kwargs"]["link"]),
        ["heading_jitter_deg", "path_length_norm", "perimeter_iou", "formation_rms_m"],
    )
    t["rdp"], t["rdp_knee"] = rdp_tables(records)
    t["smoke"] = _grouped(
        "smoke",
        "Smoke density × scene contrast: edge-detection robustness",
        _section(records, "smoke"),
        ["smoke_density", "texture_contrast"],
        lambda r: (
            r["kwargs"]["overrides"]["smoke_density"],
            r["kwargs"]["overrides"]["texture_contrast"],
        ),
        ["rgb_support", "iou", "f1_1gsd"],
    )
    t["budget"] = budget_table(records)
    return t
