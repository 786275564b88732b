"""``python -m bench``: run every benchmark module in turn (what ``make bench`` does)."""

from __future__ import annotations

import argparse
import importlib
import sys

BENCH_MODULES = (
    "bench.codec_bench",
    "bench.codec_payload_study",
    "bench.sim_bench",
    "bench.pipeline_bench",
    "bench.transport_bench",
    "bench.transport_trace",
    "bench.ground_bench",
    "bench.attack_bench",
    "bench.chaos_bench",
    "bench.hosts_bench",
    "bench.nav_bench",
    "bench.reform_bench",
    "bench.ffc_bench",
    "bench.record_bench",
    "bench.perceive_bag_bench",
)


def build_parser() -> argparse.ArgumentParser:
    return argparse.ArgumentParser(
        prog="python -m bench",
        description="Run every benchmark module in turn (what make bench does), passing each the "
        "same arguments.",
        epilog="Modules, in order: " + ", ".join(BENCH_MODULES) + ". Each has its own --help "
        "(python -m bench.codec_bench --help) and runs alone.",
    )


def main(argv: list[str]) -> int:
    build_parser().parse_known_args(argv)  # --help is ours; everything else goes to the modules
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
