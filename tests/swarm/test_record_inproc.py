"""The flight recorder on one short in-process mission: mission.mcap opens with the mcap
library, carries Foxglove's schemas and the raw radio bytes, and rebuilds the mission's own
summary (``emberline report``); a torn file is read up to its last whole chunk."""

from __future__ import annotations

import json
import math

import cv2
import jsonschema
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

import codec
from emberline.cli import OneLineErrorParser
from ground.recording import TOPICS, mission_s, parse_radio_topic, read_recording
from pipeline.geodesy import GeoOrigin, enu_to_wgs84
from swarm.inproc import MissionConfig, run_mission
from swarm.rebuild import rebuild
from swarm.recorder import MissionRecorder
from swarm.recorder_layout import LAYOUT_FILE_NAME, layout_topics
from swarm.report_cli import register
from tests.swarm._fakes import FakePerception, fake_sim

ORIGIN = GeoOrigin(38.7012, 27.9104, 240.0)


def _plain(obj):
    return json.loads(json.dumps(obj, default=str))


@pytest.fixture(scope="module")
def mission(tmp_path_factory):
    out = tmp_path_factory.mktemp("recorded")
    config = MissionConfig(
        n_agents=3,
        scenario="calm",
        duration_s=6.0,
        kill_leader_at_s=2.5,
        link_spec="loss=0.2",
        out_dir=str(out),
        record_frames_hz=0.5,
    )
    result = run_mission(config, return_result=True)
    return out, result


def _messages(path):
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        schemas = {ch.topic: summary.schemas[ch.schema_id].name for ch in summary.channels.values()}
        encodings = {ch.topic: ch.message_encoding for ch in summary.channels.values()}
        f.seek(0)
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        decoded = {}
        for _, channel, message, proto in reader.iter_decoded_messages(
            topics=["/agent/1/fix", "/leader/thermal", "/leader/rgb", TOPICS["log"]]
        ):
            decoded.setdefault(channel.topic, []).append((message, proto))
    return schemas, encodings, decoded


def test_the_rebuilt_summary_equals_the_missions_own(mission):
    out, result = mission
    rebuilt = rebuild(out / "mission.mcap")
    assert rebuilt.complete
    assert rebuilt.summary["fire_map"]["fire_map_views"] > 0  # the map was rebuilt, not empty
    assert _plain(rebuilt.summary) == _plain(result.summary)


def _report(argv) -> int:
    """``emberline report ARGV`` with only this command registered."""
    parser = OneLineErrorParser(prog="emberline")
    register(parser.add_subparsers())
    args = parser.parse_args(["report", *argv])
    return args.func(args)


def test_emberline_report_writes_the_same_summary_json(mission, tmp_path, capsys):
    out, _ = mission
    assert _report([str(out / "mission.mcap"), "--out", str(tmp_path)]) == 0
    assert json.loads((tmp_path / "summary.json").read_text()) == json.loads(
        (out / "summary.json").read_text()
    )
    assert (tmp_path / "tracks.png").stat().st_size > 0
    assert "formation RMS" in capsys.readouterr().out


def test_foxglove_schemas_and_positions_in_wgs84(mission):
    out, result = mission
    schemas, encodings, decoded = _messages(out / "mission.mcap")
    assert schemas["/agent/0/fix"] == "foxglove.LocationFix"
    assert schemas["/agent/0/pose"] == "foxglove.PoseInFrame"
    assert schemas[TOPICS["tf"]] == "foxglove.FrameTransforms"
    assert schemas[TOPICS["leader_geojson"]] == "foxglove.GeoJSON"
    assert schemas[TOPICS["leader_scene"]] == "foxglove.SceneUpdate"
    assert schemas[TOPICS["truth_geojson"]] == "foxglove.GeoJSON"
    assert schemas[TOPICS["log"]] == "foxglove.Log"
    assert schemas[TOPICS["thermal"]] == "foxglove.CompressedImage"
    assert encodings["/agent/2/figures"] == "json"
    assert encodings["/radio/0/guidance"] == "emberline-wire"
    assert "version 2" in schemas["/radio/0/guidance"]
    # agent 1's fixes are its true positions, through the mission origin
    sc = result.runtimes[1].scenario
    origin = GeoOrigin(sc.origin_lat_deg, sc.origin_lon_deg, sc.origin_alt_m)
    truth = {r["t_s"]: r for r in result.truth if r["id"] == 1}
    fixes = decoded["/agent/1/fix"]
    assert len(fixes) == len(truth)
    base_ns = read_recording(out / "mission.mcap", topics=set()).base_ns
    assert base_ns > 1_600_000_000 * 10**9  # simulated t = 0 at the run's wall-clock start
    for message, fix in fixes[::7]:
        rec = truth[round(mission_s(message.log_time, base_ns), 4)]
        lon, lat, h = enu_to_wgs84(origin, np.array([[rec["x"], rec["y"], rec["z"]]]))[0]
        assert (fix.longitude, fix.latitude, fix.altitude) == pytest.approx((lon, lat, h))
    # the kill and the handover are log lines
    texts = [log.message for _, log in decoded[TOPICS["log"]]]
    assert any("killed" in t for t in texts)
    assert len(texts) == len(result.events)


def test_foxglove_frames_and_stamps_agree(mission):
    """What Foxglove joins: every stamp is its message's log time; poses, transforms and line
    strips are in ``enu``; each fix, image and transform child names an ``agent<i>`` frame; the
    GeoJSON perimeters are closed lon/lat rings at the mission's origin."""
    out, result = mission
    sc = result.runtimes[1].scenario  # agent 0 was killed
    topics = ["/agent/0/pose", "/agent/0/fix", TOPICS["tf"], TOPICS["leader_scene"],
              TOPICS["truth_scene"], TOPICS["leader_geojson"], TOPICS["truth_geojson"],
              TOPICS["thermal"], TOPICS["log"]]  # fmt: skip
    seen: dict[str, int] = {}
    children, stamps_off = set(), []
    with open(out / "mission.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, message, m in reader.iter_decoded_messages(topics=topics):
            topic = channel.topic
            seen[topic] = seen.get(topic, 0) + 1
            stamps = [t.timestamp for t in m.transforms] if topic == TOPICS["tf"] else []
            stamps += [e.timestamp for e in m.entities] if topic.endswith("/scene") else []
            stamps += [m.timestamp] if hasattr(m, "timestamp") else []
            ns = [s.seconds * 10**9 + s.nanos for s in stamps]
            if topic == TOPICS["tf"]:  # a batch of 0.1 s, logged at its first
                stamps_off += [n - message.log_time for n in ns if not 0 <= n - message.log_time
                               <= 10**8]  # fmt: skip
                assert {t.parent_frame_id for t in m.transforms} == {"enu"}
                children |= {t.child_frame_id for t in m.transforms}
            else:
                stamps_off += [n - message.log_time for n in ns if n != message.log_time]
            if topic == "/agent/0/pose":
                assert m.frame_id == "enu"
            elif topic in ("/agent/0/fix", TOPICS["thermal"]):
                assert m.frame_id.startswith("agent")
                children.add(m.frame_id)
            elif topic.endswith("/scene"):
                assert [e.frame_id for e in m.entities] == ["enu"]
                assert all(len(line.points) >= 3 for e in m.entities for line in e.lines)
            elif topic.endswith("/geojson"):
                for feature in json.loads(m.geojson)["features"]:
                    ring = feature["geometry"]["coordinates"][0]
                    assert feature["geometry"]["type"] == "Polygon" and ring[0] == ring[-1]
                    for lon, lat in ring:  # within a few hundred metres of the origin
                        assert abs(lon - sc.origin_lon_deg) < 0.01, (lon, lat)
                        assert abs(lat - sc.origin_lat_deg) < 0.01, (lon, lat)
    assert set(seen) == set(topics), set(topics) - set(seen)
    assert not stamps_off, stamps_off[:5]
    assert children == {"agent0", "agent1", "agent2"}  # the frames /tf defines, and only them


def test_raw_radio_frames_are_the_bytes_sent_and_decode_again(mission):
    out, result = mission
    rec = read_recording(out / "mission.mcap", topics=lambda t: t.startswith("/radio/"))
    sent = {}  # (sender, term, seq) -> size, from the leaders' own truth records
    for r in result.truth:
        for s in r.get("sent_guidance", []):
            sent[(r["id"], s["term"], s["seq"])] = s["size_bytes"]
    seen = {}
    senders = set()
    for topic, _, data in rec.messages:
        key, sender = parse_radio_topic(topic)
        msg = codec.decode(data)
        assert msg.sender == sender
        senders.add(sender)
        if key == "guidance":
            assert isinstance(msg, codec.Guidance)
            seen[(sender, msg.term, msg.seq)] = len(data)
        else:
            assert isinstance(msg, codec.State)
    assert senders == {0, 1, 2}
    assert seen == sent  # every guidance the leaders sent, byte count for byte count
    assert {s for s, _, _ in seen} == {0, result.summary["handovers"][0]["new"]}


def test_figures_and_frames_channels(mission):
    out, _ = mission
    rec = read_recording(out / "mission.mcap", topics={"/agent/1/figures"})
    figures = [json.loads(d) for _, _, d in rec.messages]
    errors = [f["formation_error_m"] for f in figures if f["formation_error_m"] is not None]
    assert errors and all(math.isfinite(e) and e >= 0 for e in errors)
    with open(out / "mission.mcap", "rb") as f:  # a schema Foxglove's Plot panel reads fields of
        summary = make_reader(f).get_summary()
    (schema,) = [summary.schemas[c.schema_id] for c in summary.channels.values()
                 if c.topic == "/agent/1/figures"]  # fmt: skip
    assert schema.encoding == "jsonschema"
    schema = json.loads(schema.data)
    assert {"formation_error_m", "guidance_age_s", "loop_ms"} <= set(schema["properties"])
    for fig in figures:
        jsonschema.validate(fig, schema)
    _, _, decoded = _messages(out / "mission.mcap")
    for topic, shape in ((TOPICS["thermal"], (512, 640, 3)), (TOPICS["rgb"], (720, 1280, 3))):
        images = decoded[topic]
        assert len(images) >= 2  # 0.5 Hz over 6 s
        img = cv2.imdecode(np.frombuffer(images[0][1].data, np.uint8), cv2.IMREAD_COLOR)
        assert img.shape == shape


def test_a_torn_file_is_read_up_to_its_last_whole_chunk(mission, tmp_path):
    out, result = mission
    data = (out / "mission.mcap").read_bytes()
    torn = tmp_path / "torn.mcap"
    torn.write_bytes(data[: len(data) // 2])
    rec = read_recording(torn)
    assert not rec.complete and rec.stopped
    truth = [json.loads(d) for t, _, d in rec.messages if t == TOPICS["truth"]]
    assert 0 < len(truth) < len(result.truth)
    assert truth == result.truth[: len(truth)]  # a prefix, exactly as recorded
    assert rebuild(torn).summary["n_agents"] == 3


def test_a_bad_recording_is_one_named_line(mission, tmp_path, capsys):
    out, _ = mission
    data = (out / "mission.mcap").read_bytes()
    files = {
        "missing.mcap": None,
        "empty.mcap": b"",
        "junk.mcap": b"a text file, not a recording",
        "header.mcap": data[:30],  # the magic and part of the header
        "nometa.mcap": data[:60],  # the header, the metadata torn
    }
    wanted = {
        "missing.mcap": "missing.mcap: no such file",
        "empty.mcap": "empty.mcap: not an MCAP file (an empty file)",
        "junk.mcap": "junk.mcap: not an MCAP file (no MCAP magic at its start)",
        "header.mcap": "header.mcap: cut short before its first record (30 bytes)",
        "nometa.mcap": "nometa.mcap: cut short before its emberline.mission metadata",
    }
    for name, content in files.items():
        if content is not None:
            (tmp_path / name).write_bytes(content)
        for extra in ([], ["--radio-hex"]):
            assert _report([str(tmp_path / name), "--out", str(tmp_path / "r"), *extra]) == 2
            err = capsys.readouterr().err.strip().splitlines()
            assert len(err) == 1 and wanted[name] in err[0], (extra, err)
    unknown = tmp_path / "unknown.mcap"  # e.g. from a version with another scenario
    MissionRecorder(unknown, {"mode": "inproc", "scenario": "nope", "seed": 0}, ORIGIN).finish()
    assert _report([str(unknown), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown.mcap: its mission's unknown scenario 'nope'" in err[0], err


def test_radio_hex_lines_decode_with_codec(mission, capsys):
    out, result = mission
    assert _report([str(out / "mission.mcap"), "--radio-hex"]) == 0
    lines = capsys.readouterr().out.splitlines()
    frames = [bytes.fromhex(line) for line in lines if not line.startswith("#")]
    assert len(frames) == len(lines) // 2 > 0
    decoded = [codec.decode(f) for f in frames]
    n_guidance = sum(isinstance(m, codec.Guidance) for m in decoded)
    assert n_guidance == sum(len(r.get("sent_guidance", [])) for r in result.truth)


def test_no_record_leaves_no_other_missions_recording_beside_the_summary(tmp_path):
    stale = tmp_path / "mission.mcap"
    stale.write_bytes(b"another mission's recording")
    config = MissionConfig(n_agents=1, duration_s=1.0, out_dir=str(tmp_path), record=False)
    run_mission(config, sim_api=fake_sim(), perception_factory=FakePerception)
    assert (tmp_path / "summary.json").exists() and not stale.exists()


def test_the_foxglove_layout_refers_only_to_topics_the_recording_has(mission):
    out, _result = mission
    layout = json.loads((out / LAYOUT_FILE_NAME).read_text())
    with open(out / "mission.mcap", "rb") as f:
        reader = make_reader(f)
        topics = {ch.topic for ch in reader.get_summary().channels.values()}
        attached = {a.name: a.data for a in reader.iter_attachments()}
    assert layout_topics(layout) <= topics, layout_topics(layout) - topics
    # every follower's formation error is plotted, the thermal frames shown, the map follows 0
    paths = {p["value"] for p in layout["configById"]["Plot!emberline"]["paths"]}
    assert {f"/agent/{i}/figures.formation_error_m" for i in (1, 2)} <= paths
    assert layout["configById"]["Image!emberline"]["imageMode"]["imageTopic"] == "/leader/thermal"
    assert layout["configById"]["map!emberline"]["followTopic"] == "/agent/0/fix"
    # the same layout travels inside the recording
    assert json.loads(attached[LAYOUT_FILE_NAME]) == layout
    # every panel the layout tree names is configured, and every configured panel is placed
    placed: set[str] = set()

    def walk(node):
        if isinstance(node, str):
            placed.add(node)
        else:
            walk(node["first"])
            walk(node["second"])

    walk(layout["layout"])
    assert placed == set(layout["configById"])
