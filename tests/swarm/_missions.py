"""What real-process mission tests read off a launcher's truth records."""

from __future__ import annotations


def leaders_at(launcher, t_s: float) -> dict[int, int]:
    """``{agent id: term}`` of the agents whose latest truth record at or before ``t_s`` says
    leader, among records of the last second only (a frozen or cut-off agent says nothing)."""
    latest: dict[int, dict] = {}
    for r in launcher.truth_records():
        if t_s - 1.0 <= r["t_s"] <= t_s and r["t_s"] >= latest.get(r["id"], {}).get("t_s", -1):
            latest[r["id"]] = r
    return {i: r.get("term") for i, r in latest.items() if r.get("role") == "leader"}
