"""Writers of what a real deployment leaves behind, in the real formats ingest reads.

* Dockserver surface-dialog logs, one per surfacing call (``<glider>_modem_<YYYYMMDDTHHMMSS>.log``,
  CRLF, modem noise, ``Because:``, ``MissionName: ... MissionNum:``, ``Vehicle Name:``,
  ``Curr Time:``, ``DR  Location:``, ``GPS Location:`` in DDMM, ``sensor:`` lines with
  ``m_water_vx/vy`` and ``c_wpt_lat/lon``, ``Waypoint: (lat,lon) Range: Nm, Bearing: Ndeg, Age:``);
* ``goto_l<NN>.ma`` waypoint lists (lon before lat, DDMM) and ``<glider>_<k>.mi`` mission files;
* ``truth.parquet`` (:data:`TRUTH`): per surfacing what really happened, for scoring.

Every file says it is synthetic: a first comment line the format tolerates (the dialog's modem
noise, the mission files' ``#``), and the truth table's metadata. No wall-clock time is written:
the same scenario and seed give the same bytes.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from pipeline import geo
from pipeline.io import atomic_path, write_table
from pipeline.schema import TRUTH
from pipeline.sim.glider import Run
from pipeline.sim.noise import FIX_DECIMALS, WAYPOINT_DECIMALS
from pipeline.sim.scenario import Scenario



def _ddmm(deg: float, decimals: int) -> str:
    return f"{float(geo.decimal_to_nmea(deg, decimals)):.{decimals}f}"


def _ctime(t: pd.Timestamp) -> str:
    return f"{t:%a %b} {t.day:2d} {t:%H:%M:%S %Y}"


def _label(scenario: Scenario, seed: int) -> str:
    return (f"synthetic: written by the glider-replay simulator (scenario {scenario.name}, seed {seed}); "
            "not data of a real glider")


def _dialog(row: pd.Series, run: Run, mission_counter: int, label: str, mission_file: str) -> tuple[str, str]:
    """(file name, text) of the surface dialog of one truth row."""
    t_fix = pd.Timestamp(row.fix_time_utc)
    curr = t_fix.ceil("s") + pd.Timedelta(seconds=20)
    age = (curr - t_fix).total_seconds()
    arrive_age = (curr - pd.Timestamp(row.arrive_time_utc)).total_seconds()
    start = pd.Timestamp(run.spec.start_utc, tz="UTC")
    mt = int((curr - start).total_seconds())
    dr_lat = row.fix_lat_deg if np.isnan(row.dr_lat_deg) else row.dr_lat_deg
    dr_lon = row.fix_lon_deg if np.isnan(row.dr_lon_deg) else row.dr_lon_deg
    rng_m, brg = geo.inverse(row.fix_lat_deg, row.fix_lon_deg, row.wpt_lat_deg, row.wpt_lon_deg)
    seg = int(row.surfacing_id)
    because = {"start": "mission started [behavior surface_1 start_when = 0.0]",
               "waypoint": "Hit a waypoint [behavior surface_4 start_when = 8.0]",
               "max_dive_time": f"no comms for {run.settings.max_dive_s:.0f} secs [behavior surface_2 start_when = 12.0]",
               }[row.because]
    g = run.glider
    fix = f"{_ddmm(row.fix_lat_deg, FIX_DECIMALS)} N {_ddmm(row.fix_lon_deg, FIX_DECIMALS)} E"
    dr = f"{_ddmm(dr_lat, FIX_DECIMALS)} N {_ddmm(dr_lon, FIX_DECIMALS)} E"
    wlat, wlon = _ddmm(row.wpt_lat_deg, WAYPOINT_DECIMALS), _ddmm(row.wpt_lon_deg, WAYPOINT_DECIMALS)
    lines = [
        f"# {label}", "", "RING", "", "CONNECT 4800/ARQ/V32/LAPM",
        f" {mt - 15:5d}    Iridium console active and ready...", "", "",
        f"Glider {g} at surface.",
        f"Because:{because}",
        f"MissionName:{mission_file.upper()} MissionNum:{run.mission_id}-{seg} ({mission_counter:04d}.{seg:04d})",
        f"Vehicle Name: {g}",
        f"Curr Time: {_ctime(curr)} MT: {mt:7d}",
        f"DR  Location:  {dr} measured {arrive_age:13.3f} secs ago",
        f"GPS Location:  {fix} measured {age:13.3f} secs ago",
        f"   sensor:c_wpt_lat(lat)={wlat} {age - 2.0:13.3f} secs ago",
        f"   sensor:c_wpt_lon(lon)={wlon} {age - 2.0:13.3f} secs ago",
        f"   sensor:m_battery(volts)={14.9 - 0.004 * mt / 3600.0:.4f} {age - 5.0:13.3f} secs ago",
        f"   sensor:m_vacuum(inHg)=7.95 {age - 6.0:13.3f} secs ago",
        f"   sensor:m_water_vx(m/s)={row.water_vx_mps!r} {age - 1.0:13.3f} secs ago",
        f"   sensor:m_water_vy(m/s)={row.water_vy_mps!r} {age - 1.0:13.3f} secs ago",
        f"   sensor:m_avg_speed(m/s)={float(row.avg_speed_mps)!r} {age - 1.0:13.3f} secs ago",
        "devices:(t/m/s) errs:   0/   0/   0 warn:   0/   0/   0 odd:   0/   0/   0",
        "",
        "   Hit Control-R to RESUME the mission, i.e. dive!",
        "   Hit Control-C to END    the mission, i.e. GliderDos",
        "   Hit Control-E to extend surface time by 5 minutes.",
        "",
        "Water Velocity Calculations COMPLETE",
        f"Waypoint: ({wlat},{wlon}) Range: {float(rng_m):.0f}m, Bearing: {float(brg) % 360:.0f}deg, Age: 0:0h:m",
        f"Time until diving is: {max(int((pd.Timestamp(row.dive_time_utc) - curr).total_seconds()), 0)} secs",
        f"^R {mt + 30:5d} 32 behavior surface_4: User typed Control-R, resuming",
        "", "   I heard a Control-R", "   RESUMING MISSION", "",
    ]
    stamp = curr - pd.Timedelta(seconds=45)  # the call connected before the dialog
    return f"{g}_modem_{stamp:%Y%m%dT%H%M%S}.log", "\r\n".join(lines) + "\r\n"


def _write_text(path: Path, text: str) -> Path:
    with atomic_path(path) as tmp:
        tmp.write_bytes(text.encode("ascii"))
    return path


def mission_files(run: Run, ma_number: int, label: str) -> dict[str, str]:
    """``{file name: text}`` of the mission's ``goto_l<NN>.ma`` and ``<glider>_<k>.mi``."""
    w = np.array(run.spec.waypoints_deg)
    s = run.settings
    wpts = "\n".join(f"{_ddmm(lon, WAYPOINT_DECIMALS)}    {_ddmm(lat, WAYPOINT_DECIMALS)}" for lat, lon in w)
    ma = (f"behavior_name=goto_list\n# {label}\n# goto_l{ma_number}.ma: waypoints of mission {run.mission_id}\n\n"
          "<start:b_arg>\n"
          "\tb_arg: num_legs_to_run(nodim) -1 # loop\n"
          "\tb_arg: start_when(enum) 0 # BAW_IMMEDIATELY\n"
          "\tb_arg: list_stop_when(enum) 7 # BAW_WHEN_WPT_DIST\n"
          "\tb_arg: initial_wpt(enum) 0 # first in the list\n"
          f"\tb_arg: num_waypoints(nodim) {len(w)}\n"
          "<end:b_arg>\n<start:waypoints>\n" + wpts + "\n<end:waypoints>\n")
    mi = (f"# {label}\n# {run.glider}_{run.mission_index}.mi: mission {run.mission_id}\n\n"
          f"sensor: u_use_current_correction(nodim) {int(s.current_correction)} # 1: aim with m_water_vx/y\n"
          "sensor: c_console_on(bool) 1 # AUTO_ON_AUTO_OFF_UW_NOCD\n\n"
          "behavior: surface\n"
          "\tb_arg: start_when(enum) 8 # BAW_WHEN_HIT_WAYPOINT\n"
          f"\tb_arg: when_wpt_dist(m) {s.arrival_radius_m:g} # how close to the waypoint before surfacing\n"
          f"\tb_arg: gps_wait_time(sec) {s.gps_acquire_s:.0f} # wait for GPS\n"
          f"\tb_arg: keystroke_wait_time(sec) {s.surface_time_s:.0f} # at the surface\n"
          "\tb_arg: end_action(enum) 1 # WAIT_FOR_CTRL-C_OR_RESUME\n\n"
          "behavior: surface\n"
          "\tb_arg: start_when(enum) 12 # BAW_NOCOMM_SECS\n"
          f"\tb_arg: when_secs(sec) {s.max_dive_s:.0f} # longest time underwater\n"
          "\tb_arg: end_action(enum) 1 # WAIT_FOR_CTRL-C_OR_RESUME\n\n"
          "behavior: yo\n"
          f"\tb_arg: d_target_depth(m) {s.max_depth_m:g} # dive to\n"
          "\tb_arg: c_target_depth(m) 3 # climb to\n"
          f"\tb_arg: d_pitch_target(rad) {-np.deg2rad(s.pitch_deg):.4f} # dive pitch\n"
          f"\tb_arg: c_pitch_target(rad) {np.deg2rad(s.pitch_deg):.4f} # climb pitch\n"
          "\tb_arg: end_action(enum) 2 # RESUME\n\n"
          "behavior: goto_list\n"
          f"\tb_arg: args_from_file(enum) {ma_number} # read waypoint list from mafiles/goto_l{ma_number}.ma\n"
          "\tb_arg: start_when(enum) 0 # BAW_IMMEDIATELY\n")
    return {f"goto_l{ma_number}.ma": ma, f"{run.glider}_{run.mission_index}.mi": mi}


def write_archive(truth: pd.DataFrame, runs: list[Run], scenario: Scenario, seed: int, archive_dir: Path) -> list[Path]:
    """Write the dialogs of every truth row and the mission files of every run under
    ``archive_dir`` (``<glider>/*.log``, ``missions/*.ma``, ``missions/*.mi``)."""
    label = _label(scenario, seed)
    paths: list[Path] = []
    by_id = {r.mission_id: r for r in runs}
    for k, run in enumerate(runs):
        for name, text in mission_files(run, 10 + k, label).items():
            paths.append(_write_text(archive_dir / "missions" / name, text))
    counters = {r.mission_id: r.mission_index + 1 for r in runs}
    for row in truth.itertuples(index=False):
        run = by_id[row.mission]
        name, text = _dialog(pd.Series(row._asdict()), run, counters[row.mission], label,
                             f"{run.glider}_{run.mission_index}.mi")
        paths.append(_write_text(archive_dir / run.glider / name, text))
    return paths


def write_truth(truth: pd.DataFrame, path: Path) -> Path:
    """The truth table as Parquet (schema :data:`TRUTH`)."""
    df = truth.copy()
    df["synthetic"] = True
    return write_table(df, path, TRUTH.schema)
