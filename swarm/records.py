"""What a mission records, as it arrives: ``truth.jsonl`` and ``events.jsonl``, one JSON object a
line, flushed per object, so a launcher that dies mid-mission loses nothing recorded; and read
back (a torn last line after a crash is skipped); and a process mission's summary from those
records (:func:`summarize_processes`: the launcher's and ``emberline report``'s)."""

from __future__ import annotations

import contextlib
import json
import os
from pathlib import Path

__all__ = [
    "JsonlSink",
    "TeeSink",
    "apply_final_counters",
    "read_jsonl",
    "rewrite_jsonl",
    "summarize_processes",
    "transport_figures",
]


def read_jsonl(path: Path) -> list[dict]:
    """The JSON objects of a ``.jsonl`` file, skipping lines that do not parse (a torn last line
    after a crash); an empty list when the file does not exist."""
    out = []
    with contextlib.suppress(FileNotFoundError), Path(path).open() as f:
        for line in f:
            with contextlib.suppress(ValueError):
                obj = json.loads(line)
                if isinstance(obj, dict):
                    out.append(obj)
    return out


class JsonlSink:
    """Appends JSON objects to one file, a line each, flushed per object. The first write
    truncates it (a new mission replaces an old one in the same directory); a write after
    ``close`` appends."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.count = 0
        self._file = None

    def write(self, obj) -> None:
        if self._file is None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = self.path.open("a" if self.count else "w")
        self._file.write(json.dumps(obj, separators=(",", ":"), default=str) + "\n")
        self._file.flush()
        self.count += 1

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None


class TeeSink:
    """A :class:`JsonlSink` that also hands each object to ``also`` (the flight recorder's
    ``event``, once it exists)."""

    def __init__(self, sink: JsonlSink, also=None) -> None:
        self.sink, self.also = sink, also

    @property
    def path(self) -> Path:
        return self.sink.path

    @property
    def count(self) -> int:
        return self.sink.count

    def write(self, obj) -> None:
        self.sink.write(obj)
        if self.also is not None:
            self.also(obj)

    def close(self) -> None:
        self.sink.close()


def apply_final_counters(truth: list[dict], finals: dict[int, dict]) -> None:
    """Put each agent's clean-exit counters on its last truth record (in place, one pass).

    The runtimes' records carry counters up to their last record; the clean-exit report has the
    final ones.
    """
    last: dict[int, dict] = {}
    for rec in truth:
        last[rec.get("id")] = rec
    for i, final in finals.items():
        if i in last and final.get("counters"):
            last[i]["counters"] = final["counters"]


def rewrite_jsonl(path: Path, records: list[dict]) -> None:
    """Replace ``path`` with ``records``, a line each, atomically (a reader sees the old file or
    the new one, never half of one)."""
    tmp = path.with_suffix(".jsonl.tmp")
    with tmp.open("w") as f:
        for rec in records:
            f.write(json.dumps(rec, separators=(",", ":"), default=str) + "\n")
    os.replace(tmp, path)


def transport_figures(
    truth: list[dict], reports: dict[int, dict], latency_ms: list[float]
) -> tuple[dict, dict]:
    """The summary's transport figures from the agents' bus reports (``truth/<id>/bus`` and
    ``/final``): latency percentiles, each follower's guidance loss, every agent's bus counters
    and ``transport_lost``; and the per-link netem counters, keyed ``"sender->receiver"``."""
    from swarm.status import guidance_loss, percentiles

    losses = guidance_loss(truth)
    buses = {i: r.get("bus") or {} for i, r in sorted(reports.items())}
    figures = {
        "transport_latency_ms": percentiles(latency_ms),
        "guidance_loss": {str(k): round(v, 5) for k, v in sorted(losses.items())},
        "guidance_loss_max": max(losses.values()) if losses else None,
        "bus": {str(i): stats for i, stats in buses.items()},
        # radio messages Zenoh dropped on a full queue before any receiver saw them
        "transport_lost": sum(stats.get("transport_lost", 0) for stats in buses.values()),
    }
    links = {}
    for i, r in reports.items():
        for sender, stats in (r.get("links") or {}).items():
            links[f"{sender}->{i}"] = stats
    return figures, links


def summarize_processes(
    truth: list[dict],
    events: list[dict],
    reports: dict[int, dict],
    latency_ms: list[float],
    scenario,
    seed: int,
    *,
    world,
    formation: str,
    link: str | None,
    beacon_hz: float,
    guidance_hz: float,
    pids: dict,
    clean_exit: dict,
    kill: dict | None,
    observer,
) -> dict:
    """A process mission's summary.json from its truth records (final counters applied), events
    and the agents' latest transport reports (``SwarmLauncher.finish`` and ``emberline report``
    both call it, the second with what the recording holds)."""
    from swarm.report import summarize

    transport, links = transport_figures(truth, reports, latency_ms)
    extra = {
        "transport": "zenoh",
        "link": link or "none",
        "beacon_hz": beacon_hz,
        "guidance_hz": guidance_hz,
        "pids": pids,
        **transport,
        "clean_exit": clean_exit,
    }
    summary = summarize(
        truth,
        events,
        scenario,
        seed,
        world=world,
        formation=formation,
        link_stats=links or None,
        kill=kill,
        extra=extra,
    )
    if observer is not None:
        from swarm.firemap_figures import leader_path_m

        t_end = max((r.get("t_s", 0.0) for r in truth), default=0.0)
        summary["fire_map"] = observer.figures(t_end, leader_path_m(summary))
    return summary
