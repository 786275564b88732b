"""bench.codec_payload_study: its model of the v2 stream is the codec's, its coders decode what
they encode, the encoder-only choices never cost bits, and a quick run prints the table."""

from __future__ import annotations

import pytest

import bench.codec_payload_study as study
from bench.codec_bench import make_fronts, sizes


@pytest.fixture(scope="module")
def seed7() -> list[study.Case]:
    return study.cases_for(7)


def test_the_v2_model_is_the_codec(seed7):
    check = study.check_current(seed7)
    assert check == {"fronts": 27, "same_bits": 27, "same_payload_bytes": 27}


def test_the_current_row_is_codec_bench(seed7):
    rows = [sizes(f) for f in make_fronts(7)]
    got = study.summarise(seed7, [study.current_bits(c) for c in seed7])
    assert got["payload_bytes"] == sum(r["payload_bytes"] for r in rows)
    assert got["ratio_worst"] == max(r["payload_vs_twkb_decimal"] for r in rows)


def test_encoder_only_choices_never_cost_bits(seed7):
    for case in seed7:
        searched = study.static_rice_bits(case, study.StaticRice())
        rotated = study.static_rice_bits(case, study.StaticRice(rotate="all"))
        assert rotated <= searched <= study.current_bits(case), case.label
    # rotation finds something on these rings
    assert sum(study.static_rice_bits(c, study.StaticRice(rotate="all")) for c in seed7) < sum(
        study.static_rice_bits(c, study.StaticRice()) for c in seed7
    )


def _jumpy() -> tuple[list[int], list[int]]:
    """A ring with an outlier jump (an escape for Rice) and negative steps."""
    xs = [0, 3, 7, 12, 5000, 5004, 5001, 2, -3, -1]
    ys = [0, -2, -5, -9, -12, 40000, 39990, 20, 4, 1]
    return xs, ys


@pytest.mark.parametrize("joint", [False, True])
def test_adaptive_rice_round_trips(seed7, joint):
    model = study.AdaptiveRice(start_total=8, halve_at=16, joint=joint)
    for xs, ys in [_jumpy(), *((list(c.xs), list(c.ys)) for c in seed7[:6])]:
        bits = study.adaptive_rice_encode(xs, ys, model)
        assert set(bits) <= {"0", "1"}
        got = study.adaptive_rice_decode(bits, len(xs) - 1, xs[0], ys[0], model)
        assert got == (xs, ys)


@pytest.mark.parametrize("context", sorted(study.CONTEXT_CLASSES))
def test_arithmetic_coder_round_trips(seed7, context):
    trained = study.trained_probabilities(seed7[:3], context)
    for model in (study.ArithModel(4, context), study.ArithModel(5, context, trained)):
        for xs, ys in [_jumpy(), *((list(c.xs), list(c.ys)) for c in seed7[3:6])]:
            value, nbits = study.arith_encode(xs, ys, model)
            assert nbits == 0 or value & 1  # the trailing zeros are dropped
            got = study.arith_decode(value, nbits, len(xs) - 1, xs[0], ys[0], model)
            assert got == (xs, ys)


def test_exp_golomb_lengths():
    # order 0: 0 -> "1", 1..2 -> "01x", 3..6 -> "001xx"; order 2 adds two bits
    assert [study.exp_golomb_bits(z, 0) for z in range(7)] == [1, 3, 3, 5, 5, 5, 5]
    assert [study.exp_golomb_bits(z, 2) for z in (0, 3, 4, 11, 12)] == [3, 3, 5, 5, 7]


def test_quick_run_prints_the_table(monkeypatch, capsys):
    keep = {"current (v2, codec.encoded_size)", "k 0..15, ring start: longest"}
    variants = [v for v in study.VARIANTS if v.name in keep]
    variants.append(
        study.Variant(
            "adaptive Rice",
            "format",
            study.adaptive_rice_bits,
            lambda _cases: [study.AdaptiveRice(16, 8)],
        )
    )
    monkeypatch.setattr(study, "VARIANTS", tuple(variants))
    assert study.main(["--quick"]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    header = next(line for line in lines if line.startswith("variant"))
    assert "/twkbD" in header and "µs K=64" in header
    for name in (*keep, "adaptive Rice"):
        assert any(line.startswith(name) for line in lines), name
    assert "= codec.encoded_size payload on 54/54" in out
    assert "adaptive Rice 27/27" in out
    assert any(line.startswith("polyline package") for line in lines)


def test_the_stream_coders(seed7):
    got = study.check_streams(seed7)
    assert got["v2_same_bytes"] == "27/27"  # the study's v2 coder writes codec.bits' bytes
    assert got["v3_round_trips"] == "27/27"
    assert got["v3_coder_bits"] == got["v3_model_bits"]


@pytest.mark.parametrize("base", [None, 2, 5])
def test_stream_coder_with_escapes(base):
    xs, ys = _jumpy()
    for closed in (False, True):
        bits = study.stream_encode(closed, xs, ys, (7, -3), base)
        got_closed, got_x, got_y = study.stream_decode(bits, (7, -3), base)
        assert got_closed == closed
        if base is None or not closed:
            assert (got_x, got_y) == (xs, ys)
        else:  # the same ring, from the first vertex the encoder chose
            first = xs.index(got_x[0])
            assert (got_x, got_y) == (xs[first:] + xs[:first], ys[first:] + ys[:first])


def test_one_pass_start_is_the_cheapest_start_for_a_fixed_k():
    xs, ys = _jumpy()
    anchor = (7, -3)
    codes = study._cyclic_codes(xs, ys, 3, 1)
    k = 3

    def bits(first: int) -> int:  # start offsets and codes at k, the ring from ``first``
        rx, ry = xs[first:] + xs[:first], ys[first:] + ys[:first]
        codes = [study.zigzag(r) for v in (rx, ry) for r in study.residuals(v, 3)]
        starts = study.zigzag(rx[0] - anchor[0]), study.zigzag(ry[0] - anchor[1])
        return sum(study.varlen_bits(z) for z in starts) + sum(study.rice_bits(z, k) for z in codes)

    first = study.one_pass_start(xs, ys, anchor, lambda _zs: k, codes)
    assert bits(first) == min(bits(s) for s in range(len(xs)))


def test_combinations_table(capsys):
    assert study.main(["--quick", "--combinations"]) == 0
    lines = capsys.readouterr().out.splitlines()
    rows = [line for line in lines[2:] if line.strip()]
    assert len(rows) == 16  # every subset of the four v3 changes
    assert rows[0].startswith("none (v2, k 0..15)")
    assert rows[-1].startswith("ring start + turn + k eps/gsd + count EG")
