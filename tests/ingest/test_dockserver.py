"""Dockserver surface-dialog parser: the real rusalka log exactly, malformed inputs, a property test."""

from __future__ import annotations

from datetime import datetime, timedelta, timezone
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from pipeline.ingest.dockserver import parse_log
from tests.conftest import SHARED_DATA

RUSALKA = SHARED_DATA / "dockserver" / "rusalka_modem_20120719T154158.log"


def dialog(glider="rusalka", when=datetime(2012, 7, 19, 15, 41, 50, tzinfo=timezone.utc), age=54.489,
           lat="3330.319 N", lon="-11834.284 E", mission="rusalka-2012-200-1-2", because="Hit a waypoint",
           wpt="(3331.4822,-11835.3100) Range: 2673m, Bearing: 311deg, Age: 0:7h:m", sensors=()) -> list[str]:
    lines = [f"Glider {glider} at surface.", f"Because:{because} [behavior surface_4 start_when = 8.0]",
             f"MissionName:A.MI MissionNum:{mission} (0273.0002)", f"Vehicle Name: {glider}",
             f"Curr Time: {when.strftime('%a %b %d %H:%M:%S %Y')} MT:   34130",
             f"DR  Location:  {lat} {lon} measured     54.036 secs ago",
             "GPS TooFar:   69696969.000 N 69696969.000 E measured     1e+308 secs ago",
             f"GPS Location:  {lat} {lon} measured     {age} secs ago"]
    lines += [f"   sensor:{n}({u})={v}     {a} secs ago" for n, u, v, a in sensors]
    if wpt:
        lines.append(f"Waypoint: {wpt}")
    return lines


def write(tmp_path: Path, lines: list[str], name="x.log", eol="\r\n") -> Path:
    p = tmp_path / name
    p.write_bytes(eol.join(lines).encode())
    return p


def test_rusalka_exact_values():
    r = parse_log(RUSALKA, "rusalka")
    s = r.surfacings
    assert len(s) == 1
    row = s.iloc[0]
    assert row["time_utc"].floor("s") == pd.Timestamp("2012-07-19 15:40:55", tz="UTC")
    # Curr Time 15:41:50 - 54.489 s (first dialog) and 15:42:01 - 65.706 s (repeat) are the same fix
    assert abs(row["time_utc"] - pd.Timestamp("2012-07-19 15:40:55.511", tz="UTC")) < pd.Timedelta("1ms")
    assert row["gps_lat_deg"] == pytest.approx(33 + 30.319 / 60, abs=1e-9)
    assert round(row["gps_lat_deg"], 6) == 33.505317 and round(row["gps_lon_deg"], 6) == -118.5714
    assert round(row["wpt_lat_deg"], 6) == 33.524703 and round(row["wpt_lon_deg"], 6) == -118.5885
    assert row["wpt_range_m"] == 2673 and row["wpt_bearing_deg"] == 311
    assert row["because"] == "Hit a waypoint"
    assert row["mission"] == "rusalka-2012-200-1" and row["glider"] == "rusalka"
    assert np.isnan(row["water_vx_mps"])  # this log prints no m_water_vx line
    # both dialogs' sensor lines are kept (4 + 4), and the repeat dialog is a listed reject
    assert len(r.sensors) == 8 and set(r.sensors["sensor"]) >= {"m_battery", "m_vacuum"}
    bat = r.sensors[(r.sensors["sensor"] == "m_battery") & (r.sensors["line"] == 14)].iloc[0]
    assert bat["value"] == pytest.approx(13.0056513455484) and bat["age_s"] == pytest.approx(56.085)
    reasons = [x["reason"] for x in r.rejects]
    assert sum("repeat of the dialog" in x for x in reasons) == 1
    assert sum("GPS TooFar" in x for x in reasons) == 2 and sum("GPS Invalid" in x for x in reasons) == 2


def test_sensor_lines_give_current_and_waypoint(tmp_path):
    sensors = [("m_water_vx", "m/s", "0.1234", "12.0"), ("m_water_vy", "m/s", "-0.05", "12.0"),
               ("c_wpt_lat", "lat", "3331.4822", "3.0"), ("c_wpt_lon", "lon", "-11835.31", "3.0"),
               ("m_speed", "m/s", "69696969", "1e+308")]
    r = parse_log(write(tmp_path, dialog(sensors=sensors, wpt=None)), "d")
    row = r.surfacings.iloc[0]
    assert row["water_vx_mps"] == 0.1234 and row["water_vy_mps"] == -0.05
    assert row["wpt_lat_deg"] == pytest.approx(33 + 31.4822 / 60) and np.isnan(row["wpt_range_m"])
    sp = r.sensors[r.sensors["sensor"] == "m_speed"].iloc[0]
    assert np.isnan(sp["value"]) and np.isnan(sp["age_s"]) and pd.isna(sp["time_utc"])


def test_malformed_lines_are_rejects_not_tracebacks(tmp_path):
    good = dialog()
    lines = (["garbage \x00\xff line", "GPS Location:  3330.31"]  # truncated, outside a dialog
             + good[:7] + ["GPS Location:  3330.319 X -11834.284 E measured 54.489 secs ago"]  # bad letter
             + ["Waypoint: (3331.4822,-118"] + ["sensor:m_battery(volts)=13.0"])  # truncated lines
    r = parse_log(write(tmp_path, lines), "d")
    assert r.surfacings.empty
    reasons = " | ".join(x["reason"] for x in r.rejects)
    assert "outside a dialog" in reasons
    assert "malformed Waypoint" in reasons and "malformed sensor" in reasons
    assert "malformed GPS" in reasons or "hemisphere" in reasons
    assert "dialog without a valid GPS Location" in reasons


def test_hemisphere_letters(tmp_path):
    south = dialog(lat="3330.319 S", lon="11834.284 W")
    contradictory = dialog(lat="-3330.319 S", lon="11834.284 W",
                           when=datetime(2012, 7, 20, tzinfo=timezone.utc))
    r = parse_log(write(tmp_path, south + contradictory), "d")
    assert len(r.surfacings) == 1
    assert r.surfacings.iloc[0]["gps_lat_deg"] < 0 and r.surfacings.iloc[0]["gps_lon_deg"] < 0
    assert any("contradictory" in x["reason"] for x in r.rejects)


def test_two_gliders_out_of_order_and_repeats(tmp_path):
    t0 = datetime(2012, 7, 19, 15, 41, 50, tzinfo=timezone.utc)
    a1 = dialog(glider="rusalka", when=t0 + timedelta(hours=3), mission="rusalka-2012-200-1-3")
    a0 = dialog(glider="rusalka", when=t0)
    a0_repeat = dialog(glider="rusalka", when=t0 + timedelta(seconds=11), age=54.489 + 11)
    b0 = dialog(glider="he-ha", when=t0 + timedelta(minutes=5), mission="he-ha-2012-200-0-0", lat="3310.000 N")
    r = parse_log(write(tmp_path, a1 + b0 + a0 + a0_repeat, eol="\n"), "d")
    s = r.surfacings.sort_values("time_utc")
    assert len(s) == 3
    assert sorted(s["mission"]) == ["he-ha-2012-200-0", "rusalka-2012-200-1", "rusalka-2012-200-1"]
    assert sum("repeat" in x["reason"] for x in r.rejects) == 1
    assert set(r.sensors["mission"]) <= set(s["mission"])


def test_empty_and_binary_garbage_logs(tmp_path):
    (tmp_path / "e.log").write_bytes(b"")
    (tmp_path / "g.log").write_bytes(bytes(range(256)) * 10)
    for name in ("e.log", "g.log"):
        r = parse_log(tmp_path / name, "d")
        assert r.surfacings.empty and r.sensors.empty


_lat = st.floats(-89.9, 89.9, allow_nan=False)
_lon = st.floats(-179.9, 179.9, allow_nan=False)


def _ddmm(x: float) -> str:
    a = abs(x)
    d = int(a)
    minutes = round((a - d) * 60, 4)
    if minutes >= 60:
        d, minutes = d + 1, minutes - 60
    return f"{'-' if x < 0 else ''}{d * 100 + minutes:.4f}"


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@example(lat=33.99999999, lon=-118.99999999, wlat=0.0, wlon=-0.00001, age=0.0, vx=0.0, rng=0, brg=0, minutes=0,
         repeats=1, crlf=True, noise=[])
@given(lat=_lat, lon=_lon, wlat=_lat, wlon=_lon, age=st.floats(0.0, 3000.0),
       vx=st.floats(-2, 2), rng=st.integers(0, 99999), brg=st.integers(0, 359),
       minutes=st.integers(0, 525600), repeats=st.integers(1, 3), crlf=st.booleans(),
       noise=st.lists(st.text(st.characters(blacklist_categories=("Cs",)), max_size=40), max_size=4))
def test_parser_recovers_what_was_written(tmp_path, lat, lon, wlat, wlon, age, vx, rng, brg, minutes, repeats, crlf, noise):
    when = datetime(2016, 1, 1, tzinfo=timezone.utc) + timedelta(minutes=minutes)
    lines: list[str] = []
    for k in range(repeats):  # the same fix printed again a few seconds later
        lines += [n.replace("\r", " ").replace("\n", " ") for n in noise]
        lines += dialog(when=when + timedelta(seconds=7 * k), age=f"{age + 7 * k:.3f}",
                        lat=f"{_ddmm(lat)} N", lon=f"{_ddmm(lon)} E",
                        wpt=f"({_ddmm(wlat)},{_ddmm(wlon)}) Range: {rng}m, Bearing: {brg}deg, Age: 0:1h:m",
                        sensors=[("m_water_vx", "m/s", repr(vx), "5.0")])
    r = parse_log(write(tmp_path, lines, eol="\r\n" if crlf else "\n"), "d")
    assert len(r.surfacings) == 1
    row = r.surfacings.iloc[0]
    expected_t = pd.Timestamp(when) - pd.Timedelta(seconds=round(age, 3))
    assert abs(row["time_utc"] - expected_t) < pd.Timedelta("2ms")
    assert row["gps_lat_deg"] == pytest.approx(lat, abs=2e-6) and row["gps_lon_deg"] == pytest.approx(lon, abs=2e-6)
    assert row["wpt_lat_deg"] == pytest.approx(wlat, abs=2e-6) and row["wpt_lon_deg"] == pytest.approx(wlon, abs=2e-6)
    assert row["wpt_range_m"] == rng and row["wpt_bearing_deg"] == brg
    assert row["water_vx_mps"] == vx
    assert sum("repeat" in x["reason"] for x in r.rejects) == repeats - 1


def test_dialog_only_deployment_gives_segments(tmp_path):
    from pipeline.ingest import ingest

    later = dialog(when=datetime(2012, 7, 19, 18, 41, 50, tzinfo=timezone.utc), lat="3331.400 N", lon="-11835.300 E",
                   mission="rusalka-2012-200-1-3", because="Surface time up",
                   sensors=[("m_water_vx", "m/s", "0.1", "20.0"), ("m_water_vy", "m/s", "0.2", "20.0")])
    (tmp_path / "logs").mkdir()
    write(tmp_path / "logs", later, "later.log")
    res = ingest([RUSALKA, tmp_path / "logs"], "rus", tmp_path / "out")
    surf = pd.read_parquet(tmp_path / "out" / "rus" / "surfacings.parquet")
    seg = pd.read_parquet(tmp_path / "out" / "rus" / "segments.parquet")
    sens = pd.read_parquet(tmp_path / "out" / "rus" / "sensors.parquet")
    assert len(surf) == 2 and res.n_files == 2 and len(seg) == 1
    s = seg.iloc[0]
    assert s["start_lat_deg"] == surf.iloc[0]["last_fix_lat_deg"] and s["end_lat_deg"] == surf.iloc[1]["gps_lat_deg"]
    assert round(s["wpt_lat_deg"], 6) == 33.524703 and np.isnan(s["water_vx_mps"])
    assert s["range_wpt_m"] == pytest.approx(2673, abs=5)  # the dialog's own range to the waypoint
    assert set(sens["surfacing_id"]) == {0, 1}


def test_dialogs_merge_into_binary_surfacings(tmp_path):
    from pipeline.ingest import ingest
    from tests.conftest import SLOCUM

    ramses = SLOCUM / "gutils_mod" / "real" / "binary" / "ramses-20170905T1728"
    files = sorted(ramses.glob("ramses-2017-247-7-*.sbd"))
    ingest(files, "b", tmp_path / "bin", cache_dirs=[SLOCUM / "gutils_mod" / "real" / "cac"])
    s0 = pd.read_parquet(tmp_path / "bin" / "b" / "surfacings.parquet").iloc[1]
    fix_t = s0["time_utc"].floor("us").to_pydatetime()
    lat = f"{int(s0['gps_lat_deg']) * 100 + (s0['gps_lat_deg'] % 1) * 60:.4f} N"
    lon = f"-{int(-s0['gps_lon_deg']) * 100 + (-s0['gps_lon_deg'] % 1) * 60:.4f} E"
    log = write(tmp_path, dialog(glider="ramses", when=fix_t + timedelta(seconds=30), age=30.0, lat=lat, lon=lon,
                                 mission="ramses-2017-247-7-2", because="Hit a waypoint"), "ramses.log")
    res = ingest([*files, log], "b", tmp_path / "both", cache_dirs=[SLOCUM / "gutils_mod" / "real" / "cac"])
    surf = pd.read_parquet(tmp_path / "both" / "b" / "surfacings.parquet")
    rej = pd.read_parquet(tmp_path / "both" / "b" / "rejects.parquet")
    assert len(surf) == res.n_surfacings == len(pd.read_parquet(tmp_path / "bin" / "b" / "surfacings.parquet"))
    row = surf.iloc[1]
    assert row["because"] == "Hit a waypoint" and row["source_kind"] == "slocum" and row["wpt_range_m"] == 2673
    assert rej["reason"].str.contains("merged into").sum() == 1


def test_two_calls_of_one_surface_stay_are_one_surfacing(tmp_path):
    """A glider that calls twice during one stay (two logs, a newer fix in the second): one
    surfacing from the first fix to the last (L), the waypoint and current printed last."""
    from pipeline.ingest import ingest

    t = datetime(2012, 7, 19, 15, 41, 50, tzinfo=timezone.utc)
    first = dialog(when=t, sensors=[("m_water_vx", "m/s", "0.1", "5.0")])
    second = dialog(when=t + timedelta(minutes=4), lat="3330.400 N", lon="-11834.300 E", because="",
                    wpt="(3332.0000,-11836.0000) Range: 3000m, Bearing: 300deg, Age: 0:0h:m",
                    sensors=[("m_water_vx", "m/s", "0.2", "5.0")])
    later = dialog(when=t + timedelta(hours=3), lat="3331.000 N", mission="rusalka-2012-200-1-3")
    logs = [write(tmp_path, first, "a.log"), write(tmp_path, second, "b.log"), write(tmp_path, later, "c.log")]
    ingest(logs, "two", tmp_path / "out")
    surf = pd.read_parquet(tmp_path / "out" / "two" / "surfacings.parquet")
    sens = pd.read_parquet(tmp_path / "out" / "two" / "sensors.parquet")
    rej = pd.read_parquet(tmp_path / "out" / "two" / "rejects.parquet")
    assert len(surf) == 2
    s0 = surf.iloc[0]
    assert s0["n_fixes"] == 2 and s0["because"] == "Hit a waypoint"
    assert s0["last_fix_time_utc"] - s0["time_utc"] == pd.Timedelta(minutes=4)
    assert round(s0["last_fix_lat_deg"], 6) == round(33 + 30.4 / 60, 6)
    assert s0["wpt_lat_deg"] == pytest.approx(33 + 32 / 60) and s0["wpt_range_m"] == 3000 and s0["water_vx_mps"] == 0.2
    assert set(sens.loc[sens["source_file"].str.endswith("b.log"), "surfacing_id"]) == {0}
    assert rej["reason"].str.contains("another fix of the surface stay").sum() == 1


def test_sensor_lines_of_a_dialog_without_fix_are_kept(tmp_path):
    lines = dialog(lat="69696969.000 N", lon="69696969.000 E", sensors=[("m_battery", "volts", "14.1", "3.0")])
    r = parse_log(write(tmp_path, lines), "d")
    assert r.surfacings.empty
    assert list(r.sensors["sensor"]) == ["m_battery"] and list(r.sensors["surfacing_id"]) == [-1]
    assert any("no-value marker" in x["reason"] for x in r.rejects)
