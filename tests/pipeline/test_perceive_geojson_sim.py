"""``sim frames`` → ``perceive``: the GeoJSON perimeters land where the camera looked, in WGS84."""

from __future__ import annotations

import json

import numpy as np

from emberline.cli import main


def test_geojson_from_sim_frames_lies_inside_the_wgs84_footprint(tmp_path, capsys):
    import sim
    from pipeline.camera import CameraPose, footprint_m
    from pipeline.geodesy import GeoOrigin, enu_to_wgs84

    rec = tmp_path / "rec"
    assert main(["sim", "frames", "--scenario", "calm", "--count", "1", "--out", str(rec)]) == 0
    meta = json.loads((rec / "frames.json").read_text())
    assert main(["perceive", str(rec), "--out", str(tmp_path / "out")]) == 0, capsys.readouterr()
    geo = json.loads((tmp_path / "out" / "perimeters.geojson").read_text())
    scn = sim.scenario("calm")
    origin = GeoOrigin(scn.origin_lat_deg, scn.origin_lon_deg, scn.origin_alt_m)
    rig = sim.SensorRig(sim.World(scn, 0), 0)
    fp = footprint_m(rig.thermal, CameraPose(**meta["frames"][0]["pose"]))
    fp_ll = enu_to_wgs84(origin, fp)[:, :2]
    lo, hi = fp_ll.min(axis=0), fp_ll.max(axis=0)
    pad = 1e-6  # ~0.1 m
    rings = [r for poly in geo["features"][0]["geometry"]["coordinates"] for r in poly]
    assert rings
    for ring in rings:
        ll = np.array(ring)
        assert ((ll >= lo - pad) & (ll <= hi + pad)).all()
