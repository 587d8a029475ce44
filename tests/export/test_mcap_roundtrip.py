"""The .mcap read back with mcap.reader.make_reader + protobuf/JSON decoders equals the replay rows."""

from __future__ import annotations

import json

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from pipeline.schema import utc_ns

TOPICS = {
    "/gps/fix": "foxglove.LocationFix", "/mission/waypoint": "foxglove.LocationFix",
    "/aim/glider": "foxglove.LocationFix", "/aim/ocean": "foxglove.LocationFix",
    "/predicted/glider": "foxglove.LocationFix", "/predicted/ocean": "foxglove.LocationFix",
    "/track/position": "foxglove.LocationFix", "/enu/scene": "foxglove.SceneUpdate",
    "/map/geojson": "foxglove.GeoJSON", "/aim/diagnostics": "glider_replay.AimDiagnostics",
    "/track/current": "glider_replay.TrackSample",
}


@pytest.fixture(scope="module")
def mcap(exported):
    """(summary, metadata, {topic: [(log_time_ns, decoded message)]}) of the exported file."""
    path = exported[4][".mcap"]
    with open(path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        fh.seek(0)
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        msgs: dict[str, list] = {}
        order = []
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            order.append(message.log_time)
            if schema.encoding == "jsonschema":
                decoded = json.loads(message.data)
            else:
                decoded = DecoderFactory().decoder_for(channel.message_encoding, schema)(message.data)
            msgs.setdefault(channel.topic, []).append((message.log_time, decoded))
    return summary, meta, msgs, order


def test_topics_schemas_and_encodings(mcap):
    summary, _, _, _ = mcap
    found = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
    assert found == TOPICS
    enc = {c.topic: c.message_encoding for c in summary.channels.values()}
    assert all(enc[t] == ("json" if t in ("/aim/diagnostics", "/track/current") else "protobuf") for t in TOPICS)


def test_counts_one_aim_per_segment_per_algorithm_one_fix_per_surfacing(exported, mcap):
    _, _, inp, _, _ = exported
    _, _, msgs, _ = mcap
    n = len(inp.replay)
    for topic in ("/aim/glider", "/aim/ocean", "/predicted/glider", "/predicted/ocean", "/mission/waypoint",
                  "/aim/diagnostics", "/map/geojson", "/enu/scene"):
        assert len(msgs[topic]) == n, topic
    assert len(msgs["/gps/fix"]) == len(inp.surfacings)
    assert len(msgs["/track/position"]) == len(msgs["/track/current"]) == len(inp.tracks)


def test_log_time_is_data_utc_in_order(exported, mcap):
    _, _, inp, _, _ = exported
    summary, _, msgs, order = mcap
    assert order == sorted(order)  # written in time order
    fixes = utc_ns(inp.surfacings["time_utc"]).astype(np.int64)
    assert summary.statistics.message_start_time == fixes.min()
    assert summary.statistics.message_end_time == fixes.max()
    start = utc_ns(inp.replay["start_time_utc"]).astype(np.int64)
    assert [t for t, _ in msgs["/aim/ocean"]] == start.tolist()
    assert [t for t, _ in msgs["/track/position"]] == utc_ns(inp.tracks["time_utc"]).astype(np.int64).tolist()
    t0, fix0 = msgs["/gps/fix"][0]
    assert fix0.timestamp.seconds * 10**9 + fix0.timestamp.nanos == t0


def test_values_equal_replay_rows(exported, mcap):
    _, _, inp, geom, _ = exported
    _, _, msgs, _ = mcap
    r = inp.replay
    for topic, lat, lon in (("/aim/glider", "aim_glider_lat_deg", "aim_glider_lon_deg"),
                            ("/aim/ocean", "aim_ocean_lat_deg", "aim_ocean_lon_deg"),
                            ("/predicted/ocean", "pred_ocean_lat_deg", "pred_ocean_lon_deg"),
                            ("/mission/waypoint", "wpt_lat_deg", "wpt_lon_deg")):
        got = np.array([[m.latitude, m.longitude] for _, m in msgs[topic]])
        np.testing.assert_array_equal(got, r[[lat, lon]].to_numpy())
    diag = [m for _, m in msgs["/aim/diagnostics"]]
    for col in ("range_glider_m", "bearing_ocean_deg", "actual_error_m", "ukf_area_m2", "ocean_iterations"):
        np.testing.assert_array_equal([d[col] for d in diag], r[col].to_numpy())
    np.testing.assert_array_equal([d["aim_separation_m"] for d in diag], geom.aim_separation_m)
    pos = msgs["/track/position"]
    np.testing.assert_array_equal([m.altitude for _, m in pos], -inp.tracks["depth_m"].to_numpy())
    np.testing.assert_array_equal([m["u_east_mps"] for _, m in msgs["/track/current"]], inp.tracks["u_east_mps"])


def test_covariance_from_ukf_at_surfacings(exported, mcap):
    _, _, inp, geom, _ = exported
    _, _, msgs, _ = mcap
    fixes = [m for _, m in msgs["/gps/fix"]]
    assert fixes[0].position_covariance_type == 0  # the first fix ends no replayed dive: unknown
    for i, row in enumerate(inp.replay.itertuples()):
        fix = fixes[row.end_surfacing_id]
        assert fix.position_covariance_type == 3  # known
        cov = np.array(fix.position_covariance).reshape(3, 3)
        np.testing.assert_allclose(cov, geom.covariance_enu_m2[i].reshape(3, 3))
        # the 3-sigma semi-axes come back as 3 x sqrt(eigenvalues) of the horizontal block
        np.testing.assert_allclose(3 * np.sqrt(np.linalg.eigvalsh(cov[:2, :2]))[::-1],
                                   [row.ukf_semi_major_m, row.ukf_semi_minor_m], rtol=1e-9)


def test_scene_geojson_and_metadata(exported, mcap):
    _, mission, inp, geom, _ = exported
    _, meta, msgs, _ = mcap
    scene = msgs["/enu/scene"][2][1]
    entity = scene.entities[0]
    assert entity.frame_id == "enu" and entity.id == f"segment/{inp.replay.segment_id[2]}"
    z = [p.z for p in entity.lines[0].points]
    seg_depth = inp.tracks.loc[inp.tracks.segment_id == inp.replay.segment_id[2], "depth_m"].to_numpy()
    np.testing.assert_allclose(z, -seg_depth)
    sphere = entity.spheres[0]
    np.testing.assert_allclose([sphere.size.x, sphere.size.y, sphere.size.z], 2 * geom.ellipsoid_half_size_m[2])
    gj = json.loads(msgs["/map/geojson"][2][1].geojson)
    kinds = {f["properties"]["kind"]: f["geometry"] for f in gj["features"]}
    ring = np.array(kinds["ukf_3sigma"]["coordinates"][0])
    np.testing.assert_array_equal(ring[:, 1], geom.ellipse_lat_deg[2])
    assert kinds["leg"]["coordinates"][1] == [inp.replay.wpt_lon_deg[2], inp.replay.wpt_lat_deg[2]]
    prov = meta["provenance"]
    assert prov["deployment"] == "demo" and prov["mission"] == mission
    assert prov["ocean_source"] == "synthetic-coastal" and prov["code_version"].startswith("glider-replay ")
