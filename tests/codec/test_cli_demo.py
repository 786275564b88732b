"""``emberline codec-demo`` and its reference encoders (what the benchmark compares against)."""

from __future__ import annotations

import argparse
import io

import pytest

import codec
from codec.cli import register
from codec.demo import (
    decimal_cells,
    demo_front,
    grid_cells,
    run_demo,
    twkb_linestring,
)


def _args(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers(dest="command"))
    return parser.parse_args(["codec-demo", *argv])


def test_twkb_reference_encoder_matches_the_format_by_hand() -> None:
    # type 2 (LineString), precision 0, no metadata, 3 points, zigzag varint deltas
    # (0,0) (1,-1) (-65,0): deltas 0,0 / 1,-1 -> 2,1 / -66,1 -> 131 = 0x83 0x01, 2
    assert twkb_linestring([(0, 0), (1, -1), (-65, 0)]) == bytes(
        [0x02, 0x00, 0x03, 0x00, 0x00, 0x02, 0x01, 0x83, 0x01, 0x02]
    )


def test_decimal_cells_are_no_coarser_than_the_gsd() -> None:
    assert decimal_cells([(1.26, -0.04)], 0.15) == [(13, 0)]  # 0.1 m steps
    assert decimal_cells([(1.26, -0.04)], 0.05) == [(126, -4)]  # 0.01 m steps
    assert grid_cells([(1.26, -0.04)], 0.15) == [(8, 0)]


def test_demo_front_is_reproducible_and_simplified() -> None:
    a = demo_front(3, 30.0, 0.15, 0.45, (0.0, 0.0))
    assert a == demo_front(3, 30.0, 0.15, 0.45, (0.0, 0.0))
    assert 16 <= len(a) <= 400


def test_demo_prints_frame_decodes_within_bound_and_compares_sizes() -> None:
    out = io.StringIO()
    assert run_demo(_args("--seed", "2", "--key", "k"), out=out) == 0
    text = out.getvalue()
    assert "Guidance frame:" in text and "signed with key id" in text
    assert ": ok" in text
    for name in ("TWKB", "GeoJSON", "MAVLink"):
        assert name in text


def test_demo_budget_raises_eps_until_the_frame_fits() -> None:
    out = io.StringIO()
    run_demo(_args("--budget-bytes", "120"), out=out)
    size = int(out.getvalue().split("Guidance frame: ")[1].split(" bytes")[0])
    assert size <= 120


@pytest.mark.parametrize(
    "argv", [("--gsd-m", "0"), ("--eps-gsd", "-1"), ("--radius-m", "0"), ("--budget-bytes", "5")]
)
def test_demo_bad_options_exit_2_with_a_one_line_error(argv, capsys) -> None:
    args = _args(*argv)
    assert args.func(args) == 2
    err = capsys.readouterr().err
    assert err.startswith("emberline codec-demo: error: ")
    assert err.count("\n") == 1


def test_demo_front_encodes_as_a_closed_guidance_polyline() -> None:
    points = demo_front(1, 40.0, 0.15, 0.45, (100.0, 0.0))
    msg = codec.Guidance(
        0, 0, 0, 0, 0.15, 0.45, codec.Pose(100, 0, 90, 0), 12, (codec.Polyline(points, True),)
    )
    back = codec.decode(codec.encode(msg)).polylines[0]
    assert back.closed and len(back.points) == len(points)
