"""The report's content as blocks, rendered to Markdown (``report_md``) and to one
self-contained HTML file (``report_html``) from the same list.

Prose here carries no figure: every number the report prints is a cell of a table whose CSV
sits beside it (the test holds the report to that).
"""

from __future__ import annotations

from dataclasses import dataclass

from trials.evaluate.plots import PLOTS
from trials.evaluate.tables import Table

__all__ = ["Block", "build_blocks"]


@dataclass(frozen=True)
class Block:
    kind: str  # "h1" | "h2" | "p" | "table" | "img"
    text: str = ""
    table: Table | None = None


def _t(tables, name):
    return Block("table", table=tables[name])


def _img(stem):
    return Block("img", stem, None)


#: Section headings, in order (the test checks every one is there).
SECTIONS: tuple[str, ...] = (
    "Run",
    "Claims",
    "Scenarios",
    "Metrics",
    "Ingress speed",
    "Power",
    "Ablations",
    "Baselines",
    "Sensitivity: beacon rate and loss",
    "Sensitivity: RDP tolerance and GSD",
    "Sensitivity: smoke and contrast",
    "Embedded budget",
    "Cells",
)


def build_blocks(tables: dict[str, Table]) -> list[Block]:
    s = dict(zip(SECTIONS, SECTIONS, strict=True))
    P = lambda text: Block("p", text)  # noqa: E731
    H = lambda key: Block("h2", s[key])  # noqa: E731
    return [
        Block("h1", "Emberline against the paper's evaluation design"),
        P(
            "The paper (Evaluation Design) lists scenarios, metrics, ablations, baselines and "
            "sensitivities and publishes no numbers. This report carries that plan out on the "
            "simulator, in process on simulated time: every table is the mean ± the confidence "
            "interval over seeds (Student t, level in the run table), every cell's command and "
            "seed is in the cells table, and the CSV behind each table sits beside this file."
        ),
        H("Run"),
        _t(tables, "run"),
        H("Claims"),
        P(
            "Each claim of the abstract, with the verdict computed from the tables below. Two "
            "means are told apart only when their intervals do not overlap. Where our numbers "
            "contradict the paper, the verdict says so."
        ),
        _t(tables, "claims"),
        H("Scenarios"),
        P(
            "The proposed stack (fusion, tangent following) in each scenario at the reference "
            "speed. Coverage is the ground station's merged fire map against the truth "
            "(intersection-merge); perimeter IoU is the followers' received perimeter inside "
            "its camera footprint."
        ),
        _t(tables, "scenarios"),
        _img("iou_time"),
        H("Metrics"),
        P("Every metric as the paper defines it, on the reference mission (wind-driven)."),
        _t(tables, "metrics"),
        H("Ingress speed"),
        _t(tables, "ingress"),
        _img("ingress"),
        H("Power"),
        P(
            "A micro quadrotor's battery power from momentum theory (induced power with its "
            "forward-flight correction), blade profile drag and parasitic drag (Zeng, Xu and "
            "Zhang), plus avionics and the compute measured in flight: CPU time per agent, "
            "scaled to the SoC by the embedded budget's factor, at the stated watts per core."
        ),
        _t(tables, "power_params"),
        _t(tables, "power"),
        _t(tables, "power_check"),
        _img("power"),
        H("Ablations"),
        P(
            "Each pipeline variant flown by a whole team (guidance quality and message size), "
            "and the same variants on camera frames against the truth."
        ),
        _t(tables, "ablations"),
        _t(tables, "per_frame"),
        _img("ablations"),
        H("Baselines"),
        P(
            "A whole team flying on each baseline. The naive follow-edge leader chases the "
            "vertex after the nearest raw (unsimplified) perimeter vertex at full speed, with "
            "no look-ahead, heading filter or speed schedule. Its perception is the fusion "
            "pipeline with simplification off: the edge pixels it chases come from the fused "
            "boundary (there is no raw-edge mode without fusion)."
        ),
        _t(tables, "baselines"),
        _img("baselines"),
        H("Sensitivity: beacon rate and loss"),
        P("Links: none, Bernoulli loss, and Gilbert-Elliott (ge) loss with a mean burst."),
        _t(tables, "beacon_loss"),
        _img("beacon_loss"),
        H("Sensitivity: RDP tolerance and GSD"),
        P(
            "The tolerance is k times the GSD; the GSD follows the altitude. Corner "
            "preservation is the Hausdorff distance from the truth's corners to the simplified "
            "perimeter. The knee is the point of the bytes-against-corner-distance curve (in "
            "order of k) farthest from the chord between its ends, both axes scaled to the "
            "unit interval (Kneedle): past it, fewer bytes cost disproportionately more corner "
            "error."
        ),
        _t(tables, "rdp"),
        _t(tables, "rdp_knee"),
        _img("eps_gsd"),
        H("Sensitivity: smoke and contrast"),
        P(
            "Edge-detection robustness: the share of boundary samples the RGB edges support, "
            "and the perimeter's IoU, as smoke thickens and the scene's texture contrast varies."
        ),
        _t(tables, "smoke"),
        _img("smoke"),
        H("Embedded budget"),
        P(
            "CPU time per frame of the fusion pipeline on one core of this host (single "
            "threaded), scaled to a Cortex-A76-class SoC by the factor below, against the "
            "paper's target. The clock is what the host reported; it was not pinned."
        ),
        _t(tables, "budget"),
        _t(tables, "scaling"),
        _img("budget"),
        H("Cells"),
        P("Cells that did not finish, each on its own row (empty when all did)."),
        _t(tables, "failures"),
        P("Every cell: its seed, outcome and the exact command that re-runs it alone."),
        _t(tables, "cells"),
    ]


def captions() -> dict[str, str]:
    return dict(PLOTS)
