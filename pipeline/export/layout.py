"""The Foxglove layout of the replay MCAP files (``docs/foxglove_layout.json`` is rendered from it:
``python -m pipeline.export.layout > docs/foxglove_layout.json``; a test keeps them equal).

Map (fixes, waypoints, every registered method's aims, predictions, track, legs and UKF
ellipses), 3D in the ``enu`` frame (sawtooth, current arrows, UKF ellipsoids) and plots (depth
and model current along the path, aim differences and misses per segment, every registered
method's realised miss). The aims' topics and colours come from the registry
(:mod:`pipeline.aiming`), so the rendered layout changes when a method is registered. Topics:
``docs/entities.md``.
"""

from __future__ import annotations

import json

import foxglove.layouts as fl

from pipeline import aiming
from pipeline.aiming.points import hex_color
from pipeline.export.mcap_writer import realised_field
from pipeline.export.rerun_writer import PREDICTED

#: map colours of the topics that are not an aiming method's
OTHER_COLORS = {"/gps/fix": "#ffffff", "/mission/waypoint": "#facc15", "/track/position": "#1e40af",
                "/map/geojson": "#ef4444"}
#: a predicted surfacing is its method's colour mixed with this much white
PREDICTED_LIGHTEN = 0.4


def map_colors() -> dict[str, str]:
    """Topic -> colour on the map: ``/aim/<method>`` in each registered method's colour, the
    predicted surfacings lighter, then the rest."""
    aims = {f"/aim/{m.name}": hex_color(m.color) for m in aiming.methods()}
    pred = {f"/predicted/{n}": hex_color(aiming.get(n).color, PREDICTED_LIGHTEN) for n in PREDICTED}
    return aims | pred | OTHER_COLORS


def _plot(title: str, series: list[tuple[str, str]]) -> fl.PlotPanel:
    return fl.PlotPanel(title=title, config=fl.PlotConfig(paths=[fl.PlotSeries(value=v, label=lab) for v, lab in series]))


def layout() -> fl.Layout:
    """The replay layout: map and 3D on top, plots below."""
    colors = map_colors()
    map_panel = fl.MapPanel(title="Map", config=fl.MapConfig(
        topic_colors=colors, follow_topic="/track/position",
        topic_config={t: fl.MapTopicSettings(history_mode="all") for t in colors}))
    three_d = fl.ThreeDeePanel(title="3D ENU (m)", config=fl.ThreeDeeConfig(
        follow_tf="enu", fixed_frame="enu", topics={"/enu/scene": fl.BaseRendererSceneUpdateTopicSettings(visible=True)}))
    track = _plot("Along the path", [("/track/position.altitude", "z = -depth (m): deeper is lower"),
                                     ("/track/current.u_east_mps", "current east (m/s)"),
                                     ("/track/current.v_north_mps", "current north (m/s)")])
    aims = _plot("Per segment", [("/aim/diagnostics.aim_separation_m", "|A_glider - A_ocean| (m)"),
                                 ("/aim/diagnostics.actual_error_m", "actual error (m)"),
                                 ("/aim/diagnostics.pred_glider_miss_m", "predicted miss, glider aim (m)"),
                                 ("/aim/diagnostics.ukf_semi_major_m", "UKF 3-sigma semi-major (m)")])
    realised = _plot("Realised miss per method (m)", [(f"/aim/diagnostics.{realised_field(m.name)}", m.name)
                                                      for m in aiming.methods()])
    return fl.Layout(content=fl.SplitContainer(direction="column", items=[
        fl.SplitItem(proportion=3, content=fl.SplitContainer(direction="row", items=[
            fl.SplitItem(proportion=1, content=map_panel), fl.SplitItem(proportion=1, content=three_d)])),
        fl.SplitItem(proportion=2, content=fl.SplitContainer(direction="row", items=[
            fl.SplitItem(proportion=1, content=track), fl.SplitItem(proportion=1, content=aims),
            fl.SplitItem(proportion=1, content=realised)])),
    ]))


def layout_json() -> str:
    """The layout as indented JSON text (ends with a newline)."""
    return json.dumps(json.loads(layout().to_json()), indent=2) + "\n"


if __name__ == "__main__":
    print(layout_json(), end="")
