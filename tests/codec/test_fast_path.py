"""The fast path (`codec.fast`) against the construct path (`codec.reference`): the same
bytes, the same messages, and the same error (class and text) for every input."""

from __future__ import annotations

import dataclasses

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import codec
from codec import reference
from codec.golden import GOLDEN_KEY, GOLDEN_VECTORS
from tests.codec import test_encode_errors as errors
from tests.codec.strategies import ROBUST, messages

GOLDEN_FRAMES = [bytes.fromhex(v.hex) for v in GOLDEN_VECTORS]


def _outcome(fn, *args, **kwargs) -> tuple[str, object]:
    """What a call gives: its value, or its exception's class, text and field."""
    try:
        return "ok", fn(*args, **kwargs)
    except Exception as exc:  # the outcome is what is compared
        return "raised", (type(exc), str(exc), getattr(exc, "field", None))


def _same_encode(msg, key=None) -> bytes | None:
    fast = _outcome(codec.encode, msg, key=key)
    slow = _outcome(reference.encode, msg, key=key)
    assert fast == slow
    return fast[1] if fast[0] == "ok" else None


def _same_decode(data, key=None) -> None:
    fast = _outcome(codec.decode, data, key=key)
    slow = _outcome(reference.decode, data, key=key)
    assert fast == slow
    # == alone would let through True for 1, 1 for 1.0 or 0.0 for -0.0; repr does not
    assert repr(fast) == repr(slow)


@settings(max_examples=150, **ROBUST)
@given(messages, st.booleans())
def test_random_messages_encode_and_decode_alike(msg, signed: bool) -> None:
    key = GOLDEN_KEY if signed else None
    frame = _same_encode(msg, key)
    if frame is not None:
        _same_decode(frame, key)
        _same_decode(frame)


@settings(max_examples=150, **ROBUST)
@given(messages, st.data())
def test_mutated_and_truncated_frames_decode_alike(msg, data) -> None:
    frame = _same_encode(msg)
    if frame is None:
        return
    cut = data.draw(st.integers(0, len(frame)))
    _same_decode(frame[:cut])
    # A changed body with a valid CRC: reaches the body parsers, not just the CRC check.
    body = bytearray(frame[:-2])
    for at in data.draw(st.lists(st.integers(0, len(body) - 1), min_size=1, max_size=3)):
        body[at] ^= data.draw(st.integers(1, 255))
    extra = data.draw(st.binary(max_size=3))
    for mutated in (bytes(body), bytes(body) + extra, bytes(body[: max(cut - 2, 0)])):
        _same_decode(mutated + codec.crc16(mutated).to_bytes(2, "big"))


@settings(max_examples=150, **ROBUST)
@given(st.sampled_from(GOLDEN_FRAMES), st.binary(min_size=1, max_size=40), st.integers(0, 60))
def test_spliced_frames_with_a_valid_crc_decode_alike(frame, junk, at) -> None:
    body = frame[:-2]
    at = min(at, len(body))
    body = body[:at] + junk + body[at + len(junk) :]
    _same_decode(body + codec.crc16(body).to_bytes(2, "big"))
    _same_decode(body + codec.crc16(body).to_bytes(2, "big"), key=GOLDEN_KEY)


@settings(max_examples=150, **ROBUST)
@given(st.binary(max_size=200))
def test_random_bytes_decode_alike(data: bytes) -> None:
    _same_decode(data)
    _same_decode(data + codec.crc16(data).to_bytes(2, "big"))


@pytest.mark.parametrize("vector", GOLDEN_VECTORS, ids=lambda v: v.name)
def test_golden_vectors_on_both_paths(vector) -> None:
    key = GOLDEN_KEY if vector.signed else None
    frame = bytes.fromhex(vector.hex)
    assert codec.encode(vector.message, key=key) == reference.encode(vector.message, key=key)
    assert codec.encode(vector.message, key=key) == frame
    assert codec.decode(frame, key=key) == reference.decode(frame, key=key) == vector.message


def _error_cases():
    for field, value, _ in errors.GUIDANCE_CASES:
        yield dataclasses.replace(errors.GUIDANCE, **{field: value})
    for field, value, _ in errors.STATE_CASES:
        yield dataclasses.replace(errors.STATE, **{field: value})
    for field, value, _ in errors.POSE_CASES:
        pose = dataclasses.replace(errors.POSE, **{field: value})
        yield dataclasses.replace(errors.GUIDANCE, pose=pose)
        yield dataclasses.replace(errors.STATE, pose=pose)
    bad_polylines = [
        None,
        (errors.FRONT,) * 256,
        (errors.FRONT, "front"),
        (codec.Polyline((), True),),
        (codec.Polyline(((0.0, 0.0),) * 1025, False),),
        (codec.Polyline(((0.0, 0.0), (float("nan"), 1.0)), False),),
        (codec.Polyline(((0.0, 0.0), (9e4, 0.0)), False),),
        (codec.Polyline(((1.0, 2.0, 3.0),), False),),
        (codec.Polyline(((1.0, "2"),), False),),
        (codec.Polyline(5, False),),
        (codec.Polyline(((0.0, 0.0), (1.0, 1.0)), False, ((0, 5),)),),
    ]
    for polylines in bad_polylines:
        yield dataclasses.replace(errors.GUIDANCE, polylines=polylines)
    yield dataclasses.replace(errors.GUIDANCE, pose=(1.0, 2.0, 3.0, 0.0))
    yield dataclasses.replace(errors.GUIDANCE, footprint=((0.0, 0.0),))
    yield dataclasses.replace(errors.GUIDANCE, confidence=2.0)
    yield dataclasses.replace(errors.GUIDANCE, sender=True)  # accepted: an int subclass
    points = tuple((float(i % 2) * 80000.0, float(i) * 70.0) for i in range(400))
    yield dataclasses.replace(
        errors.GUIDANCE, gsd_m=0.001, polylines=(codec.Polyline(points, False),)
    )
    yield from (None, "guidance", errors.POSE, errors.FRONT)


@pytest.mark.parametrize("msg", list(_error_cases()))
def test_every_encode_error_case_is_the_same_on_both_paths(msg) -> None:
    _same_encode(msg)
    _same_encode(msg, key=GOLDEN_KEY)


def test_construct_path_is_callable_and_bad_keys_fail_alike() -> None:
    msg = GOLDEN_VECTORS[0].message
    assert _outcome(codec.encode, msg, key=42) == _outcome(reference.encode, msg, key=42)
    frame = GOLDEN_FRAMES[0]
    assert _outcome(codec.decode, frame, key=3.5) == _outcome(reference.decode, frame, key=3.5)
    _same_decode("not bytes")


@pytest.mark.parametrize("vector", GOLDEN_VECTORS, ids=lambda v: v.name)
def test_the_fast_path_takes_the_golden_vectors(vector) -> None:
    from codec.fast import decode_body_fast, encode_body_fast

    frame = bytes.fromhex(vector.hex)
    body = frame[: -2 - (7 if vector.signed else 0)]
    assert encode_body_fast(vector.message, vector.signed) == body
    assert decode_body_fast(body, frame[0] & 0x0F) == vector.message


@pytest.mark.parametrize("gsd_m", [0.001, 0.01])
@pytest.mark.parametrize("step_cells", [16383, 16384, 32767, 32768, 40000, 65535, 65536, 120000])
@pytest.mark.parametrize("sign", [1, -1])
def test_large_steps_take_the_same_path_as_the_reference(gsd_m, step_cells, sign) -> None:
    # a step past the predictor's tables (a 40 m jump at 1 mm cells) once indexed the
    # tables' negative half: wrong bytes, decoded 65 m away; such steps go to the reference
    jump_m = sign * step_cells * gsd_m
    points = ((0.0, 0.0), (0.0, 0.0), (jump_m, 0.0), (0.0, jump_m / 2))
    msg = codec.Guidance(
        sender=0, seq=0, ts_ms=0, term=0, gsd_m=gsd_m, eps_m=0.0,
        pose=codec.Pose(0.0, 0.0, 0.0, 0.0), v_mps=0.0,
        polylines=(codec.Polyline(points, False, ()),), footprint=(), confidence=None,
    )  # fmt: skip
    frame = _same_encode(msg)
    if frame is not None:
        _same_decode(frame)
        back = codec.decode(frame).polylines[0].points
        assert abs(back[2][0] - jump_m) <= gsd_m / 2 + 1e-9


class _SubPolyline(codec.Polyline):
    __slots__ = ()


_FRONT = ((12.0, 25.0), (40.0, 31.5), (55.2, 10.1))
_CORNERS = ((0.0, 0.0), (40.0, 0.0), (40.0, 40.0), (0.0, 40.0))


def _front(points=_FRONT, border=()):
    return codec.Polyline(points, False, border)


def _as_array():  # a documented points type the fast path declines (goes to construct)
    import numpy as np

    return _front(np.array(_FRONT))


# Single-pass inputs the construct path accepts. The fast path used to read them (footprint,
# border runs, points) before declining on something later, so the construct path got them
# exhausted: border runs dropped from the bytes silently, or a different error or outcome.
_SINGLE_PASS = {
    "border generator, then array points": lambda: (
        (_front(border=(r for r in ((0, 1),))), _as_array()),
        (),
    ),
    "border run iterator, then array points": lambda: (
        (_front(border=(iter((1, 1)),)), _as_array()),
        (),
    ),
    "border generator over 255 bytes": lambda: (
        (_front(tuple((float(i), 0.0) for i in range(200)), (r for r in _RUNS)),),
        (),
    ),
    "footprint generator, then array points": lambda: ((_as_array(),), (c for c in _CORNERS)),
    "footprint corner iterators, then array points": lambda: (
        (_as_array(),),
        tuple(iter(c) for c in _CORNERS),
    ),
    "point iterators, then array points": lambda: (
        (_front(tuple(iter(p) for p in _FRONT)), _as_array()),
        (),
    ),
    "point iterators, then a vertex out of range": lambda: (
        (_front(tuple(iter(p) for p in _FRONT)), _front(((9e4, 0.0),))),
        (),
    ),
    "border generator on a Polyline subclass": lambda: (
        (_SubPolyline(_FRONT, False, (r for r in ((0, 2),))),),
        (),
    ),
}
_RUNS = tuple((2 * i, 1) for i in range(64))  # 2 + 4 * 64 bytes of border TLV


@pytest.mark.parametrize("make", _SINGLE_PASS.values(), ids=_SINGLE_PASS.keys())
def test_single_pass_inputs_reach_the_construct_path_unread(make) -> None:
    def message():
        polylines, footprint = make()
        return dataclasses.replace(errors.GUIDANCE, polylines=polylines, footprint=footprint)

    fast = _outcome(codec.encode, message())
    assert fast == _outcome(reference.encode, message())
    if fast[0] == "ok":
        _same_decode(fast[1])


@pytest.mark.parametrize(
    ("make", "cls", "n"),
    [
        ("make_pose", codec.Pose, 4),
        ("make_guidance", codec.Guidance, 11),
        ("make_state", codec.State, 15),
    ],
)
def test_stand_in_constructors_build_the_dataclass(make, cls, n) -> None:
    from codec import fast_make

    values = tuple(f"field {i}" for i in range(n))  # a swapped pair of fields fails
    built = getattr(fast_make, make)(*values)
    assert type(built) is cls
    assert built == cls(*values)
    assert repr(built) == repr(cls(*values))
    assert hash(built) == hash(cls(*values))
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(built, dataclasses.fields(cls)[0].name, 1)


def test_stand_in_polyline_is_the_dataclass() -> None:
    from codec.fast_make import make_polyline

    built = make_polyline(((1.0, 2.0),), True)
    assert type(built) is codec.Polyline
    assert built == codec.Polyline(((1.0, 2.0),), True)
    assert repr(built) == repr(codec.Polyline(((1.0, 2.0),), True))


@pytest.mark.parametrize("vector", GOLDEN_VECTORS, ids=lambda v: v.name)
def test_decoded_messages_copy_pickle_and_replace_as_the_reference(vector) -> None:
    import copy
    import pickle

    key = GOLDEN_KEY if vector.signed else None
    fast = codec.decode(bytes.fromhex(vector.hex), key=key)
    slow = reference.decode(bytes.fromhex(vector.hex), key=key)
    for clone in (pickle.loads(pickle.dumps(fast)), copy.copy(fast), copy.deepcopy(fast)):
        assert type(clone) is type(slow)
        assert clone == slow
        assert repr(clone) == repr(slow)
    assert pickle.dumps(fast) == pickle.dumps(slow)
    assert dataclasses.replace(fast, seq=7) == dataclasses.replace(slow, seq=7)
    assert dataclasses.asdict(fast) == dataclasses.asdict(slow)
    assert type(fast.pose) is codec.Pose
    assert all(type(p) is codec.Polyline for p in getattr(fast, "polylines", ()))
