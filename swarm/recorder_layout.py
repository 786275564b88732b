"""A Foxglove layout for a mission recording, so nobody has to build one panel by panel.

``foxglove-layout.json`` is written beside ``mission.mcap`` (and attached to it): in Foxglove,
*Layouts → Import from file…* and the recording opens on

* a **Map** of every agent's ``LocationFix`` and the leader's and the true perimeters (GeoJSON),
  following agent 0;
* a **3D** view in the local ENU frame (the agents through ``/tf``, both perimeters as line
  strips);
* a **Plot** of each follower's formation error and guidance age (``/agent/<i>/figures``);
* the **Log** of mode, role and handover events (``/events``);
* with recorded frames, an **Image** panel on the leader's thermal frames.

Pure: :func:`foxglove_layout` builds the JSON object from the team size and the topics; the
panel types and config keys are Foxglove's own layout format (what *Export layout* writes).
"""

from __future__ import annotations

import json
from pathlib import Path

from ground.recording import ENU_FRAME, TOPICS

__all__ = ["LAYOUT_FILE_NAME", "foxglove_layout", "layout_topics", "write_layout"]

LAYOUT_FILE_NAME = "foxglove-layout.json"


def _fix(i: int) -> str:
    return f"/agent/{i}/fix"


def _figures(i: int) -> str:
    return f"/agent/{i}/figures"


def foxglove_layout(n_agents: int, *, frames: bool, origin_lat_lon: tuple[float, float]) -> dict:
    """The layout's JSON object for a team of ``n_agents`` (``frames``: an Image panel too)."""
    if n_agents < 1:
        raise ValueError(f"n_agents must be at least 1, not {n_agents}")
    lat, lon = origin_lat_lon
    followers = range(1, n_agents) if n_agents > 1 else range(1)
    plot_paths = [
        {
            "value": f"{_figures(i)}.formation_error_m",
            "enabled": True,
            "timestampMethod": "receiveTime",
            "label": f"agent {i} formation error (m)",
        }
        for i in followers
    ] + [
        {
            "value": f"{_figures(i)}.guidance_age_s",
            "enabled": True,
            "timestampMethod": "receiveTime",
            "label": f"agent {i} guidance age (s)",
        }
        for i in followers
    ]
    scene = [TOPICS["leader_scene"], TOPICS["truth_scene"]]
    config = {
        "map!emberline": {
            "center": {"lat": lat, "lon": lon},
            "zoomLevel": 17,
            "layer": "map",
            "followTopic": _fix(0),
            "disabledTopics": [],
            "topicColors": {
                TOPICS["truth_geojson"]: "#ff4b00",
                TOPICS["leader_geojson"]: "#2f7df6",
            },
        },
        "3D!emberline": {
            "followTf": ENU_FRAME,
            "followMode": "follow-position",
            "topics": {topic: {"visible": True} for topic in scene},
            "transforms": {"visible": True, "showLabel": True, "axisScale": 5},
            "scene": {"enableStats": False},
        },
        "Plot!emberline": {
            "title": "formation error and guidance age",
            "paths": plot_paths,
            "showLegend": True,
            "legendDisplay": "floating",
            "xAxisVal": "timestamp",
            "isSynced": True,
        },
        "RosOut!emberline": {"topicToRender": TOPICS["log"], "minLogLevel": 1, "searchTerms": []},
    }
    right_bottom: object = {
        "first": "Plot!emberline",
        "second": "RosOut!emberline",
        "direction": "row",
        "splitPercentage": 60,
    }
    if frames:
        config["Image!emberline"] = {"imageMode": {"imageTopic": TOPICS["thermal"]}}
        right_bottom = {
            "first": right_bottom,
            "second": "Image!emberline",
            "direction": "row",
            "splitPercentage": 70,
        }
    layout = {
        "first": "map!emberline",
        "second": {
            "first": "3D!emberline",
            "second": right_bottom,
            "direction": "column",
            "splitPercentage": 50,
        },
        "direction": "row",
        "splitPercentage": 45,
    }
    return {
        "configById": config,
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": {"speed": 1},
        "layout": layout,
    }


def layout_topics(layout: dict) -> set[str]:
    """Every topic a layout refers to (a plot path's topic is the part before the first '.')."""
    out: set[str] = set()
    for panel in layout["configById"].values():
        for key in ("followTopic", "topicToRender"):
            if key in panel:
                out.add(panel[key])
        out.update(panel.get("topicColors", {}))
        out.update(panel.get("topics", {}))
        out.update(p["value"].split(".", 1)[0] for p in panel.get("paths", ()))
        image = panel.get("imageMode", {}).get("imageTopic")
        if image:
            out.add(image)
    return out


def write_layout(path: Path, layout: dict) -> bytes:
    """Write the layout as JSON at ``path``; its bytes (the recording attaches them too)."""
    data = (json.dumps(layout, indent=2) + "\n").encode()
    Path(path).write_bytes(data)
    return data
