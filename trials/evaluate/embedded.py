"""The embedded budget: per-frame latency on this host, scaled to a Cortex-A76-class SoC.

The paper's loop target is "under 50 ms on an embedded SoC". We measure the pipeline's CPU
time per frame on one core of this host (``time.process_time`` around one frame, single
threaded) and scale it by the ratio of single-core performance between this host's core and
a Cortex-A76 core. The factor and its source are stated here and printed in the report; the
host's CPU model and current clock are recorded beside it (we cannot pin the frequency without
privileges, so the clock reading is what the run saw).
"""

from __future__ import annotations

import platform
from pathlib import Path

__all__ = [
    "PAPER_LOOP_MS",
    "SCALE_FACTOR",
    "SCALE_FACTOR_HIGH",
    "SCALE_HOST",
    "SCALE_SOURCE",
    "host_cpu",
]

#: The paper's loop target, ms per frame.
PAPER_LOOP_MS = 50.0
#: host core time x SCALE_FACTOR = Cortex-A76 core time (central value).
SCALE_FACTOR = 2.5
#: the pessimistic end of the range the source gives.
SCALE_FACTOR_HIGH = 3.0
SCALE_SOURCE = (
    "single-core Geekbench 6 scores (Geekbench Browser): a Raspberry Pi 5 (4x Cortex-A76 at "
    "2.4 GHz) scores about 750-900; server x86 cores of the EPYC class at 2.4-3.0 GHz score "
    "about 1500-2200, a ratio of about 1.7-2.9. We take 2.5 as the central factor and 3 as "
    "the pessimistic one; a Cortex-A76 SoC at a lower clock (e.g. 2.0 GHz) would need more. "
    "NumPy/OpenCV kernels use NEON on the SoC as they use AVX2 here, so the ratio of generic "
    "single-core scores is the fairest single number we have; a run on the SoC itself is "
    "the real test."
)

#: The host the factor is stated for (another host's cores need their own factor).
SCALE_HOST = (
    "a server x86 core of the EPYC class at 2.4-3.0 GHz, as the source compares; on a faster "
    "desktop or laptop core the factor is larger and the scaled figures are too low"
)


def host_cpu() -> dict[str, str]:
    """The CPU model and its current clock as /proc/cpuinfo reports them (empty if unknown)."""
    found: dict[str, str] = {}
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            name, _, value = line.partition(":")
            if name.strip() in ("model name", "cpu MHz"):
                found.setdefault(name.strip(), value.strip())
    except OSError:
        pass
    model = found.get("model name") or platform.processor() or "unknown"
    return {"cpu_model": model, "cpu_mhz": found.get("cpu MHz") or "unknown"}
