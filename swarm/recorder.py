"""The flight recorder: a mission as ``mission.mcap``, written as it flies, that Foxglove opens.

``MissionRecorder`` is fed what the launcher or the in-process runner already has (the truth
records, the raw radio frames, the events, the agents' reports) and writes it with the ``mcap``
library. Its layout (topics, raw frame channels, the clock) is ``ground.recording``.

Encoding: Foxglove's well-known schemas in **protobuf** (``foxglove_schemas_protobuf``): each
schema is written once per file as a descriptor set and each message is a few dozen bytes of
C-serialised protobuf, where JSON schema encoding would spend a ``json.dumps`` and 3-5x the
bytes on every pose. The records our own report reads back (truth, events, reports) go as the
JSON bytes they arrived in (schema encoding ``jsonschema``), unparsed and unchanged; the raw
radio frames as the bytes that went on the air.

Safety: chunks are zstd-compressed and closed at ``chunk_bytes`` or every ``flush_s`` seconds
of wall time, whichever comes first, and flushed to the file then; so after a SIGKILL the
stream reader (``ground.recording.read_recording``) recovers everything up to the last chunk.
``finish`` writes the outcome metadata, the index and the footer (the launcher calls it on a
clean end, Ctrl-C and SIGTERM alike).
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

from ground.recording import (
    RADIO_ENCODING,
    RADIO_SCHEMA,
    RADIO_SCHEMA_ENCODING,
    TOPICS,
    heard_topic,
    radio_topic,
    s_to_ns,
)
from pipeline.geodesy import GeoOrigin
from swarm import recorder_messages as fm

__all__ = [
    "MissionRecorder",
    "RecorderOptions",
    "mission_origin",
    "open_mission_recorder",
    "remove_recording",
]

_JSON_SCHEMA = b'{"type":"object"}'
#: The truth perimeter's period, mission s (the fire moves a few metres in it; one costs ~7 ms).
TRUTH_PERIMETER_S = 5.0
#: The leader's sent perimeter is drawn at most this often, mission s (each guidance's bytes
#: are on its raw channel anyway; decoding and converting one costs ~2 ms).
LEADER_PERIMETER_S = 1.0
#: FrameTransforms of this span of mission time go out as one message, s.
TF_BATCH_S = 0.1
_LEADER_RGBA = (1.0, 0.55, 0.0, 1.0)
_TRUTH_RGBA = (0.85, 0.0, 0.0, 0.8)


@dataclass(frozen=True)
class RecorderOptions:
    """How to record: ``frames_hz`` the leader's frames (0: none, the default); a chunk is
    closed and flushed at ``chunk_bytes`` or after ``flush_s`` of wall time."""

    frames_hz: float = 0.0
    flush_s: float = 1.0
    chunk_bytes: int = 1 << 18


class MissionRecorder:
    """Writes one mission to ``path`` (created; an old file there is replaced).

    Parameters
    ----------
    mission : the mission's settings (scenario, seed, knobs, team, rates, mode: what the report
        needs to rebuild the summary), stored as the ``emberline.mission`` metadata.
    origin : the mission's ENU origin in WGS84.
    base_ns : Unix time of mission t = 0 in ns (on simulated time, when the run started).
    world : the sim world (``truth_polygons_m``) for the truth perimeter and frames, or None.
    """

    def __init__(
        self,
        path,
        mission: dict,
        origin: GeoOrigin,
        *,
        base_ns: int = 0,
        world=None,
        seed: int = 0,
        options: RecorderOptions | None = None,
    ) -> None:
        from mcap.writer import CompressionType, Writer

        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.origin, self.base_ns, self.world, self.seed = origin, int(base_ns), world, seed
        self.options = options or RecorderOptions()
        self._file = self.path.open("wb")
        self._writer = Writer(
            self._file, chunk_size=self.options.chunk_bytes, compression=CompressionType.ZSTD
        )
        self._writer.start(profile="", library="emberline flight recorder")
        self._schemas: dict[object, int] = {}
        self._channels: dict[str, int] = {}
        self._last_flush = time.monotonic()
        self._next_truth_perimeter_s = 0.0
        self._next_frame_s = 0.0
        self._pending_fixes: list[tuple] = []
        self._pending_tf: list = []  # FrameTransforms not yet written, from _tf_ns on
        self._tf_ns = 0
        self._next_leader_perimeter_s = 0.0
        self._leader: dict | None = None  # the latest truth record of the highest-term leader
        self._rig = None
        self.count = 0
        self.busy_s = 0.0  # time inside the recorder (perf_counter: its CPU plus any preemption)
        self.closed = False
        meta = {**mission, "base_ns": self.base_ns, "origin": vars(origin)}
        self._writer.add_metadata("emberline.mission", _json_values(meta))
        self._flush()

    # -- channels -------------------------------------------------------------------------

    def _proto_channel(self, topic: str, msg_type) -> int:
        cid = self._channels.get(topic)
        if cid is None:
            from mcap_protobuf.schema import register_schema

            sid = self._schemas.get(msg_type)
            if sid is None:
                sid = self._schemas[msg_type] = register_schema(self._writer, msg_type)
            cid = self._channels[topic] = self._writer.register_channel(topic, "protobuf", sid)
        return cid

    def _json_channel(self, topic: str, schema_name: str, schema: bytes = _JSON_SCHEMA) -> int:
        cid = self._channels.get(topic)
        if cid is None:
            sid = self._schemas.get(schema_name)
            if sid is None:
                sid = self._writer.register_schema(schema_name, "jsonschema", schema)
                self._schemas[schema_name] = sid
            cid = self._channels[topic] = self._writer.register_channel(topic, "json", sid)
        return cid

    def _radio_channel(self, topic: str, key: str, sender: int) -> int:
        cid = self._channels.get(topic)
        if cid is None:
            sid = self._schemas.get(RADIO_SCHEMA)
            if sid is None:
                sid = self._writer.register_schema(
                    RADIO_SCHEMA, RADIO_SCHEMA_ENCODING, b"see codec/SPEC.md"
                )
                self._schemas[RADIO_SCHEMA] = sid
            meta = {"zenoh_key": key, "sender": str(int(sender))}
            cid = self._writer.register_channel(topic, RADIO_ENCODING, sid, meta)
            self._channels[topic] = cid
        return cid

    def _put(self, channel_id: int, ns: int, data: bytes) -> None:
        self._writer.add_message(channel_id, log_time=ns, data=data, publish_time=ns)
        self.count += 1

    def _proto(self, topic: str, msg, ns: int) -> None:
        self._put(self._proto_channel(topic, type(msg)), ns, msg.SerializeToString())

    # -- what a mission feeds it ----------------------------------------------------------

    def ns(self, t_s: float) -> int:
        return self.base_ns + s_to_ns(t_s)

    def truth(self, payload: bytes, rec: dict) -> None:
        """One truth record: the raw JSON, and the agent on the map, in ENU and plotted."""
        if self.closed:
            return
        c0 = time.perf_counter()
        ns = self.ns(float(rec.get("t_s", 0.0)))
        self._put(self._json_channel(TOPICS["truth"], "emberline.TruthRecord"), ns, payload)
        if all(k in rec for k in ("id", "x", "y", "z")):
            i = int(rec["id"])
            self._pending_fixes.append(fm.fix_row(rec, ns))  # to WGS84 in batches (flush)
            pose, tf = fm.agent_messages(rec, ns)
            self._proto(f"/agent/{i}/pose", pose, ns)
            if self._pending_tf and abs(ns - self._tf_ns) > s_to_ns(TF_BATCH_S):
                self._write_tf()
            if not self._pending_tf:
                self._tf_ns = ns
            self._pending_tf.append(tf)
            fig = self._json_channel(f"/agent/{i}/figures", "emberline.Figures", fm.FIGURES_SCHEMA)
            self._put(fig, ns, fm.figures_json(rec))
            if rec.get("role") == "leader" and rec.get("term", 0) >= (self._leader or {}).get(
                "term", -1
            ):
                self._leader = rec
        self._after_write(c0)

    def radio(self, key: str, sender: int, payload: bytes, t_s: float, *, heard: bool = False):
        """One radio frame, byte for byte: as it went on the air (``heard``: as the mission's
        ground station received it over its own link, on simulated time). A guidance on the
        air also draws the leader's perimeter (GeoJSON in WGS84, line strips in ENU)."""
        if self.closed:
            return
        c0 = time.perf_counter()
        ns = self.ns(t_s)
        topic = heard_topic(key, sender) if heard else radio_topic(key, sender)
        self._put(self._radio_channel(topic, key, sender), ns, bytes(payload))
        if key == "guidance" and not heard and t_s >= self._next_leader_perimeter_s:
            self._next_leader_perimeter_s = t_s + LEADER_PERIMETER_S
            self._leader_perimeter(payload, ns)
        self._after_write(c0)

    def _leader_perimeter(self, payload: bytes, ns: int) -> None:
        import codec

        try:
            msg = codec.decode(bytes(payload))  # no key: a trusted record, read offline
        except codec.DecodeError:
            return  # a malformed frame stays on its raw channel, and only there
        if not isinstance(msg, codec.Guidance):
            return
        rings = [p.points for p in msg.polylines]
        closed = [p.closed for p in msg.polylines]
        props = {"kind": "leader_perimeter", "leader": msg.sender, "term": msg.term}
        geojson = fm.perimeter_geojson(rings, closed, self.origin, props)
        self._proto(TOPICS["leader_geojson"], geojson, ns)
        scene = fm.perimeter_scene(rings, closed, ns, "leader_perimeter", _LEADER_RGBA, 0.5)
        self._proto(TOPICS["leader_scene"], scene, ns)

    def event(self, event: dict) -> None:
        """One mission event: the JSON object and a Foxglove log line."""
        if self.closed:
            return
        c0 = time.perf_counter()
        ns = self.ns(float(event.get("t_s", 0.0)))
        data = json.dumps(event, separators=(",", ":"), default=str).encode()
        self._put(self._json_channel(TOPICS["events"], "emberline.Event"), ns, data)
        self._proto(TOPICS["log"], fm.event_log(event, ns), ns)
        self._after_write(c0)

    def report(self, sender: int, kind: str, obj: dict, t_s: float) -> None:
        """An agent's transport report (``bus`` while flying, ``final`` at its exit)."""
        if self.closed:
            return
        c0 = time.perf_counter()
        data = json.dumps({"agent": sender, "kind": kind, "report": obj}, default=str).encode()
        ns = self.ns(t_s)
        self._put(self._json_channel(TOPICS["reports"], "emberline.AgentReport"), ns, data)
        self._after_write(c0)

    def tick(self, t_s: float) -> None:
        """Mission time passed ``t_s``: the truth perimeter (every ``TRUTH_PERIMETER_S``) and
        the leader's frames (``frames_hz``) when due."""
        if self.closed or self.world is None:
            return
        c0 = time.perf_counter()
        if t_s >= self._next_truth_perimeter_s:
            self._next_truth_perimeter_s = t_s + TRUTH_PERIMETER_S
            self._truth_perimeter(t_s)
        hz = self.options.frames_hz
        if hz > 0 and self._leader is not None and t_s >= self._next_frame_s:
            self._next_frame_s = t_s + 1.0 / hz
            self._frames(self._leader)
        self._after_write(c0)

    def _truth_perimeter(self, t_s: float) -> None:
        rings = [r.tolist() for r in self.world.truth_polygons_m(t_s)]
        if not rings:
            return
        ns = self.ns(t_s)
        closed = [True] * len(rings)
        props = {"kind": "truth_perimeter", "t_s": round(t_s, 3)}
        geojson = fm.perimeter_geojson(rings, closed, self.origin, props)
        self._proto(TOPICS["truth_geojson"], geojson, ns)
        scene = fm.perimeter_scene(rings, closed, ns, "truth_perimeter", _TRUTH_RGBA, 0.0)
        self._proto(TOPICS["truth_scene"], scene, ns)

    def _frames(self, rec: dict) -> None:
        """The leader's thermal and RGB frames, rendered from the world at its recorded true
        pose and time (the world is a function of scenario, seed and t)."""
        import cv2
        from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage

        import sim
        from pipeline.camera import CameraPose
        from sim.views import false_colour_thermal

        if self._rig is None:
            self._rig = sim.SensorRig(self.world, self.seed)
        t_s = float(rec["t_s"])
        pose = CameraPose(rec["x"], rec["y"], rec["z"], rec.get("yaw", 0.0), -math.pi / 2)
        pair = self._rig.render(pose, t_s)
        thermal = false_colour_thermal(pair)  # the snapshots' log-stretched inferno
        ns = self.ns(t_s)
        frame = fm.agent_frame(rec["id"])
        for topic, image in ((TOPICS["thermal"], thermal), (TOPICS["rgb"], pair.rgb)):
            ok, jpeg = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, 80])
            if ok:
                msg = CompressedImage(
                    timestamp=fm.stamp(ns), frame_id=frame, data=jpeg.tobytes(), format="jpeg"
                )
                self._proto(topic, msg, ns)

    # -- flushing and finishing -----------------------------------------------------------

    def _after_write(self, c0: float) -> None:
        if time.monotonic() - self._last_flush >= self.options.flush_s:
            self._flush()
        self.busy_s += time.perf_counter() - c0

    def _write_tf(self) -> None:
        items, self._pending_tf = self._pending_tf, []
        if items:
            self._proto(TOPICS["tf"], fm.transforms(items), self._tf_ns)

    def _write_fixes(self) -> None:
        """The pending LocationFixes, converted to WGS84 in one call (pymap3d's per-call cost is
        most of a single fix's)."""
        rows, self._pending_fixes = self._pending_fixes, []
        for ns, fix in fm.location_fixes(self.origin, rows):
            self._proto(f"/agent/{int(fix.frame_id[5:])}/fix", fix, ns)

    def _flush(self) -> None:
        """Close the chunk in progress and push it to the file (what a SIGKILL keeps)."""
        self._write_fixes()
        self._write_tf()
        self._writer.flush()
        self._last_flush = time.monotonic()

    def attach(self, name: str, media_type: str, data: bytes) -> None:
        """An MCAP attachment (a file that travels inside the recording)."""
        self._writer.add_attachment(self.base_ns, self.base_ns, name, media_type, data)

    def finish(self, outcome: dict | None = None) -> None:
        """The outcome metadata, the summary section and the footer; the file is closed. Safe
        to call twice."""
        if self.closed:
            return
        self.closed = True
        try:
            self._write_fixes()
            self._write_tf()
            if outcome:
                self._writer.add_metadata("emberline.outcome", _json_values(outcome))
            self._writer.finish()
        finally:
            self._file.close()


#: The settings both mission kinds (``MissionConfig``, ``SwarmOptions``) put in the metadata.
_MISSION_FIELDS = (
    "scenario", "seed", "n_agents", "duration_s", "formation", "beacon_hz", "guidance_hz",
    "kill_leader_at_s",
)  # fmt: skip


def open_mission_recorder(
    out_dir, mode: str, config, world, *, base_ns: int, frames_hz: float, **extra
) -> MissionRecorder:
    """The recorder of a mission: ``out_dir/mission.mcap``, its ``emberline.mission`` metadata
    the settings ``emberline report`` needs from ``config`` (an in-process ``MissionConfig`` or
    the launcher's ``SwarmOptions``), ``mode`` (``inproc``, ``processes``) and ``extra``."""
    from ground.recording import FILE_NAME

    mission = {
        "mode": mode,
        **{k: getattr(config, k) for k in _MISSION_FIELDS},
        "scenario_overrides": [list(kv) for kv in config.scenario_overrides],
        **extra,
    }
    from swarm.recorder_layout import LAYOUT_FILE_NAME, foxglove_layout, write_layout

    origin = mission_origin(world.scenario)
    recorder = MissionRecorder(
        Path(out_dir) / FILE_NAME,
        mission,
        origin,
        base_ns=base_ns,
        world=world,
        seed=config.seed,
        options=RecorderOptions(frames_hz=frames_hz),
    )
    # a Foxglove layout for this team beside the file and inside it
    layout = foxglove_layout(
        config.n_agents, frames=frames_hz > 0, origin_lat_lon=(origin.lat_deg, origin.lon_deg)
    )
    data = write_layout(Path(out_dir) / LAYOUT_FILE_NAME, layout)
    recorder.attach(LAYOUT_FILE_NAME, "application/json", data)
    return recorder


def remove_recording(out_dir) -> None:
    """Remove a recording (and its layout) an earlier mission left in ``out_dir``: a mission that
    does not record must not list, or be rebuilt from, another mission's file."""
    from ground.recording import FILE_NAME
    from swarm.recorder_layout import LAYOUT_FILE_NAME

    for name in (FILE_NAME, LAYOUT_FILE_NAME):
        (Path(out_dir) / name).unlink(missing_ok=True)


def mission_origin(scenario) -> GeoOrigin:
    """A scenario's ENU origin in WGS84."""
    return GeoOrigin(scenario.origin_lat_deg, scenario.origin_lon_deg, scenario.origin_alt_m)


def _json_values(d: dict) -> dict[str, str]:
    """MCAP metadata holds strings: every value as JSON (floats exact, by repr)."""
    return {str(k): json.dumps(v, default=str) for k, v in d.items()}
