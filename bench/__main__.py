"""``python -m bench``: run every benchmark module in turn (what ``make bench`` does)."""

from __future__ import annotations

import importlib
import sys

BENCH_MODULES = (
    "bench.codec_bench",
    "bench.sim_bench",
    "bench.pipeline_bench",
    "bench.transport_bench",
    "bench.ground_bench",
    "bench.attack_bench",
    "bench.chaos_bench",
    "bench.hosts_bench",
)


def main(argv: list[str]) -> int:
    status = 0
    for name in BENCH_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:
                print(f"# {name}: not built yet, skipped")
                continue
            raise
        print(f"# {name}")
        status |= int(module.main(argv) or 0)
    return status


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
