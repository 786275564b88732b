"""``python -m codec``: decode, encode, explain and stream, on the golden vectors and on bad
input (one line naming what is wrong, exit 2; a bad frame in a capture is a line, not a stop)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from codec.explain import explain
from codec.golden import GOLDEN_KEY, GOLDEN_VECTORS
from codec.inspector import main

FRAMES = {v.name: bytes.fromhex(v.hex) for v in GOLDEN_VECTORS}


@pytest.mark.parametrize("name", sorted(FRAMES))
def test_decode_then_encode_gives_the_same_frame(name, capsys, tmp_path):
    frame = FRAMES[name]
    signed = frame[1] & 0x01
    argv_key = []
    if signed:
        key_file = tmp_path / "swarm.key"
        key_file.write_text(GOLDEN_KEY.secret.hex())
        argv_key = ["--key-file", str(key_file), "--key-id", str(GOLDEN_KEY.key_id)]
    assert main(["decode", frame.hex(), "--compact", *argv_key]) == 0
    message = capsys.readouterr().out
    assert json.loads(message)["type"] in ("Guidance", "State")
    (tmp_path / "m.json").write_text(message)
    assert main(["encode", str(tmp_path / "m.json"), *argv_key]) == 0
    assert capsys.readouterr().out.strip() == frame.hex()


@pytest.mark.parametrize("name", sorted(FRAMES))
def test_explain_accounts_for_every_bit_of_the_frame(name):
    frame = FRAMES[name]
    _msg, rows = explain(frame)
    at = 0
    for row in rows:
        assert row.offset_bits == at, row
        at += row.width_bits
    assert at == 8 * len(frame)
    names = [r.name for r in rows]
    assert names[0] == "kind" and names[-1] == "crc"
    if frame[1] & 0x01:
        assert "key_id" in names and "tag" in names


def test_explain_reads_the_si_values_of_the_fields(capsys):
    frame = FRAMES["guidance-two-fronts"]
    assert main(["explain", frame.hex()]) == 0
    out = capsys.readouterr().out
    assert "gsd_m" in out and "0.25" in out and "polylines[0].rice_k" in out
    assert "residual" in out and "CRC-16/CCITT-FALSE" in out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["decode", "0011"], "shorter than the 13-byte minimum"),
        (["decode", "21zz"], "not hex at character 2"),
        (["decode", "210"], "odd count"),
        (["encode", '{"type": "Guidance", "sender": 1}'], "missing seq"),
        (["encode", '{"type": "Status"}'], "type: want 'Guidance' or 'State'"),
        (["encode", "{not json"], "not JSON at line 1 column 2"),
        (["decode", "00", "--key-file", "/nonexistent/key"], "cannot read it"),
        (["decode", FRAMES["guidance-signed"].hex(), "--key-file", __file__], "AuthError"),
    ],
)
def test_bad_input_is_one_line_naming_what_is_wrong(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and message in err, err


def test_a_bad_frame_in_a_capture_is_a_line_and_the_stream_goes_on(tmp_path, capsys):
    good = FRAMES["state-follower"]
    bad = bytearray(good)
    bad[5] ^= 0x40  # the CRC no longer matches
    text = f"# capture\n{good.hex()}\n\n{bytes(bad).hex()}\nnothex\n{good.hex()}\n"
    (tmp_path / "cap.txt").write_text(text)
    assert main(["stream", str(tmp_path / "cap.txt")]) == 1
    lines = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    assert [x["at"] for x in lines] == ["line 2", "line 4", "line 5", "line 6"]
    assert "error" not in lines[0] and "CRC" in lines[1]["error"] and "error" in lines[2]
    binary = b"".join(len(f).to_bytes(2, "big") + f for f in (good, good)) + b"\x00\x09abc"
    (tmp_path / "cap.bin").write_bytes(binary)
    assert main(["stream", str(tmp_path / "cap.bin"), "--format", "len16"]) == 1
    lines = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    assert len(lines) == 3 and "cut short" in lines[2]["error"]


def test_python_m_codec_runs_the_inspector():
    done = subprocess.run(
        [sys.executable, "-m", "codec", "decode", FRAMES["guidance-empty"].hex(), "--compact"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["type"] == "Guidance"
