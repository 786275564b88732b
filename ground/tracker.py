"""The bridge's sans-I/O core: guidance payloads in, the newest guidance and its GeoJSON out.

Keeps the newest guidance of the highest leadership term (within a term: the newest
timestamp, then sequence number, both compared modulo their wrap, so a reordered or duplicated
older message never replaces a newer one). A payload that does not decode, or fails the
swarm's key, is counted as malformed and dropped.
"""

from __future__ import annotations

import codec
from agents.replay import seq_delta, ts_delta_ms
from ground.geojson import guidance_to_geojson
from pipeline.geodesy import GeoOrigin

__all__ = ["GuidanceTracker", "is_newer_guidance"]


def is_newer_guidance(msg, best) -> bool:
    """True when guidance ``msg`` should replace ``best`` (the one shown now, or None).

    A higher leadership term wins, a lower one never does; within a term the later ``ts_ms``
    wins, then the later ``seq`` (uint32 / uint16 serial arithmetic, so the wraps are handled).
    The same (term, ts_ms, seq) again is a duplicate: not newer.
    """
    if best is None or msg.term > best.term:
        return True
    if msg.term < best.term:
        return False  # a stale leader's guidance
    d_ts = ts_delta_ms(msg.ts_ms, best.ts_ms)
    if d_ts != 0:
        return d_ts > 0
    return seq_delta(msg.seq, best.seq) > 0


class GuidanceTracker:
    """Sans-I/O core of the bridge: guidance payloads in, the GeoJSON to write (or None) out.

    Parameters
    ----------
    origin : GeoOrigin
        The mission's ENU origin.
    key : codec key or None
        The swarm's authentication key (as for ``codec.decode``); a frame that fails it, or any
        undecodable payload, is counted as malformed.

    Attributes
    ----------
    counts : dict
        ``guidance`` (decoded), ``malformed``, ``written`` (newer guidance turned into GeoJSON).
    best : codec.Guidance or None
        The guidance shown now.
    """

    def __init__(self, origin: GeoOrigin, key=None) -> None:
        self.origin = origin
        self.key = key
        self.best = None
        self.counts = {"guidance": 0, "malformed": 0, "written": 0}

    def offer(self, payload: bytes) -> dict | None:
        """One received ``guidance`` payload; the FeatureCollection to write when it is newer."""
        try:
            msg = codec.decode(payload, key=self.key)
        except codec.DecodeError:
            self.counts["malformed"] += 1
            return None
        if not isinstance(msg, codec.Guidance):
            self.counts["malformed"] += 1
            return None
        self.counts["guidance"] += 1
        if not is_newer_guidance(msg, self.best):
            return None
        self.best = msg
        self.counts["written"] += 1
        return guidance_to_geojson(msg, self.origin)
