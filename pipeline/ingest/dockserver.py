"""Dockserver surface-dialog logs (``*.log``): CRLF or LF, modem noise between dialogs.

A dialog starts at ``Vehicle Name:``; the ``Because:`` and ``MissionName: ... MissionNum:``
lines printed just before it belong to it, and so does the ``Waypoint:`` line printed after
it. Its fix is ``GPS Location:`` (``TooFar`` / ``Invalid`` are not fixes) at ``Curr Time``
minus the fix age. Dialogs repeating the same fix (one call often prints the dialog twice)
are one surfacing; the repeats are listed in the rejects. Positions are DDMM with the sign
carrying the hemisphere and the letters N / E (Slocum's convention); S / W letters are
accepted with a positive DDMM, anything else is a reject.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.geo import SLOCUM_NO_VALUE, nmea_to_decimal
from pipeline.ingest.build import finish_surfacings
from pipeline.ingest.dives import MAX_SPEED_MPS
from pipeline.ingest.files import NUMBER_RE as _NUM
from pipeline.ingest.files import TIME_RANGE_S, UNASSIGNED, mission_from_full_filename, utc_from_s
from pipeline.ingest.reasons import reason_from_because
from pipeline.schema import SENSORS, SURFACINGS

_KEY = re.compile(r"^\s*(Vehicle Name:|Curr Time:|DR\s+Location:|GPS\s+\w+\s*:|sensor:|Waypoint:|Because:|MissionName:)")
_VEHICLE = re.compile(r"^\s*Vehicle Name:\s*([A-Za-z0-9_\-]+)\s*$")
_TIME = re.compile(r"^\s*Curr Time:\s*([A-Z][a-z]{2} [A-Z][a-z]{2}\s+\d{1,2} \d\d:\d\d:\d\d \d{4})(?:\s+MT:\s*\d+)?\s*$")
_POS = rf"({_NUM})\s+([A-Za-z])\s+({_NUM})\s+([A-Za-z])\s+measured\s+({_NUM})\s+secs ago\s*$"
_DR = re.compile(rf"^\s*DR\s+Location:\s*{_POS}")
_GPS = re.compile(rf"^\s*GPS\s+(Location|TooFar|Invalid)\s*:\s*{_POS}")
_SENSOR = re.compile(rf"^\s*sensor:\s*([A-Za-z_]\w*)\(([^()]*)\)=({_NUM})\s+({_NUM})\s+secs ago\s*$")
_WPT = re.compile(rf"^\s*Waypoint:\s*\(\s*({_NUM})\s*,\s*({_NUM})\s*\)\s*Range:\s*({_NUM})\s*m,\s*"
                  rf"Bearing:\s*({_NUM})\s*deg,\s*Age:\s*(\S+)\s*$")
_MISSION = re.compile(r"^\s*MissionName:\s*(\S+)\s+MissionNum:\s*(\S+)")
#: ages at or above this are "no value" (1e+308 secs ago)
_NO_AGE = 1e300
#: dialogs whose fixes differ by at most this are the same fix
SAME_FIX_S = 2.0


@dataclass
class Dialog:
    line: int
    glider: str
    because: str = ""
    mission: str = ""
    time_s: float = np.nan
    fix: tuple[float, float, float] | None = None  # time_s, lat_deg, lon_deg
    dr: tuple[float, float] | None = None
    wpt: tuple[float, float, float, float] | None = None  # lat, lon, range_m, bearing_deg
    sensors: list[tuple[int, str, str, float, float]] = field(default_factory=list)


@dataclass
class LogParse:
    """Surfacings (SURFACINGS columns), sensors (SENSORS columns; surfacing_id indexes the
    surfacings rows, -1 when unmatched) and reject dicts of one log."""

    surfacings: pd.DataFrame
    sensors: pd.DataFrame
    rejects: list[dict]


#: the fields of a sensor record of :class:`LogRows` (``curr_s``: the dialog's ``Curr Time``, s)
_SENSOR_ROW = ("surfacing_id", "mission", "glider", "line", "sensor", "units", "value", "age_s", "curr_s")


@dataclass
class LogRows:
    """The records of one log (:func:`read_log`) before they become tables (:func:`log_frames`):
    surfacing dicts (SURFACINGS columns but ``dr_error_m``; ``surfacing_id`` numbers them in the
    log), sensor tuples (:data:`_SENSOR_ROW`; ``surfacing_id`` -1 for a dialog without a fix)
    and reject dicts."""

    path: Path
    surfacings: list[dict]
    sensors: list[tuple]
    rejects: list[dict]

    def missions(self) -> set[str]:
        """The missions its surfacings name (not UNASSIGNED)."""
        return {r["mission"] for r in self.surfacings} - {UNASSIGNED}


def _in_range(t_s: float) -> bool:
    return bool(np.isfinite(t_s)) and TIME_RANGE_S[0] <= t_s < TIME_RANGE_S[1]


def _because(line: str) -> str:
    """The text of a ``Because:`` line, its trailing ``[behavior ... start_when = K]`` code kept."""
    return line.split("Because:", 1)[1].strip()


def _without_code(text: str) -> str:
    """A ``Because:`` text without its trailing ``[...]`` code (linear, no regex)."""
    if text.endswith("]") and "[" in text:
        text = text[:text.index("[")]
    return text.strip()


def _lines(path: Path) -> list[str]:
    return re.split(r"\r\n|\n|\r", path.read_bytes().decode("utf-8", errors="replace"))


def log_missions(path: Path) -> list[str]:
    """Missions named by the ``MissionNum:`` lines of a log (cheap scan)."""
    found = {mission_from_full_filename(m.group(2)) for line in _lines(path) if (m := _MISSION.match(line))}
    return sorted(m for m in found if m)


def _dec(ddmm: float) -> float:
    """Scalar DDMM -> decimal degrees (NaN when not a position)."""
    return float(nmea_to_decimal(float(ddmm)))


def _position(m: re.Match, o: int = 0) -> tuple[float, float, float] | str:
    """(lat_deg, lon_deg, age_s) from a DR/GPS match (groups from 1 + o), or why it is not a position."""
    lat, ns, lon, ew, age = float(m[1 + o]), m[2 + o].upper(), float(m[3 + o]), m[4 + o].upper(), float(m[5 + o])
    if abs(lat) == SLOCUM_NO_VALUE or abs(lon) == SLOCUM_NO_VALUE:
        return "no-value marker 69696969"
    if ns not in "NS" or ew not in "EW":
        return f"hemisphere letters {ns}/{ew} are not N/S and E/W"
    if (ns == "S" and lat < 0) or (ew == "W" and lon < 0):
        return f"negative DDMM with hemisphere letter {ns}/{ew} is contradictory"
    lat = -lat if ns == "S" else lat
    lon = -lon if ew == "W" else lon
    la, lo = _dec(lat), _dec(lon)
    if not (np.isfinite(la) and np.isfinite(lo)) or abs(la) > 90 or abs(lo) > 180:
        return "not a DDMM position on Earth"
    if not np.isfinite(age) or age >= _NO_AGE or age < 0:
        return "fix age is 'no value' (1e+308 secs ago) or negative"
    return la, lo, age


def parse_dialogs(path: Path) -> tuple[list[Dialog], list[dict]]:
    """Every dialog of the log, and reject dicts for lines that start like a dialog line but do
    not parse, GPS lines that are not fixes, and lines outside any dialog."""
    rejects: list[dict] = []
    dialogs: list[Dialog] = []
    pending_because, pending_mission = "", ""
    cur: Dialog | None = None

    def rej(n: int, why: str, kind: str = "record") -> None:
        rejects.append({"source_file": str(path), "position": f"line {n}", "kind": kind, "reason": why,
                        "mission": (cur.mission if cur else "") or pending_mission})

    for n, line in enumerate(_lines(path), start=1):
        key = _KEY.match(line)
        if not key:
            continue  # modem noise, menus, housekeeping: not records
        word = key.group(1).split()[0].rstrip(":")
        if (m := _VEHICLE.match(line)):
            cur = Dialog(line=n, glider=m[1], because=pending_because, mission=pending_mission)
            dialogs.append(cur)
            pending_because, pending_mission = "", ""
        elif word == "Because":
            pending_because = _because(line)  # with its [behavior ... start_when = K] part: reason_from_because
        elif (m := _MISSION.match(line)):
            pending_mission = mission_from_full_filename(m[2]) or ""
            if not pending_mission:
                rej(n, f"MissionNum {m[2]!r} is not <glider>-<year>-<yday>-<mission>-<segment>")
        elif cur is None:
            rej(n, f"{word} line outside a dialog (no Vehicle Name before it)")
        elif (m := _TIME.match(line)):
            try:
                t_s = datetime.strptime(" ".join(m[1].split()), "%a %b %d %H:%M:%S %Y").replace(
                    tzinfo=timezone.utc).timestamp()
            except ValueError as exc:
                rej(n, f"Curr Time does not parse ({exc})")
                continue
            if _in_range(t_s):
                cur.time_s = t_s
            else:
                cur.time_s = np.nan
                rej(n, f"Curr Time {m[1]!r} is not between 1990 and 2100")
        elif (m := _GPS.match(line)):
            pos = _position(m, 1)
            if m[1] != "Location":
                rej(n, f"GPS {m[1]} line is not a fix", "fix")
            elif isinstance(pos, str):
                rej(n, f"GPS Location: {pos}", "fix")
            elif not np.isfinite(cur.time_s):
                rej(n, "GPS Location before any valid Curr Time in the dialog", "fix")
            elif not _in_range(cur.time_s - pos[2]):
                rej(n, f"GPS Location: fix age {pos[2]:g} s puts the fix before 1990", "fix")
            else:
                cur.fix = (cur.time_s - pos[2], pos[0], pos[1])
        elif (m := _DR.match(line)):
            pos = _position(m)
            if isinstance(pos, str):
                rej(n, f"DR Location: {pos}")
            else:
                cur.dr = (pos[0], pos[1])
        elif (m := _SENSOR.match(line)):
            value, age = float(m[3]), float(m[4])
            if age < _NO_AGE and np.isfinite(cur.time_s) and not _in_range(cur.time_s - age):
                rej(n, f"sensor {m[1]}: age {age:g} s puts the update before 1990 or after the call")
                continue
            cur.sensors.append((n, m[1], m[2], np.nan if abs(value) == SLOCUM_NO_VALUE else value,
                                np.nan if age >= _NO_AGE else age))
        elif (m := _WPT.match(line)):
            la, lo = _dec(m[1]), _dec(m[2])
            if np.isfinite(la) and np.isfinite(lo) and abs(la) <= 90 and abs(lo) <= 180:
                cur.wpt = (la, lo, float(m[3]), float(m[4]))
            else:
                rej(n, "Waypoint is not a DDMM position on Earth")
        else:
            rej(n, f"malformed {word} line")
    return dialogs, rejects


def _firmware(sens: dict[str, float], because: str) -> dict[str, object]:
    """The surfacing columns a dialog's ``sensor:`` lines and ``Because:`` give: the current it
    prints (the one in force when the dialog ran), u_use_current_correction, m_avg_speed, and
    the surface reason."""
    vx, vy = sens.get("m_water_vx", np.nan), sens.get("m_water_vy", np.nan)
    corr, speed = sens.get("u_use_current_correction", np.nan), sens.get("m_avg_speed", np.nan)
    have_v = np.isfinite(vx) and np.isfinite(vy)
    return {
        "water_vx_mps": vx, "water_vy_mps": vy, "water_v_source": "dialog" if have_v else "none",
        "first_fix_water_vx_mps": np.nan, "first_fix_water_vy_mps": np.nan,
        "current_correction": bool(corr != 0) if np.isfinite(corr) else None,
        "current_correction_source": "dialog" if np.isfinite(corr) else "none",
        "avg_speed_mps": speed if 0 < speed < MAX_SPEED_MPS else np.nan,
        "avg_speed_source": "dialog" if 0 < speed < MAX_SPEED_MPS else "none",
        "surface_reason": reason_from_because(because) if because else "unknown",
        "surface_reason_source": "dialog" if because else "none",
    }


def read_log(path: Path, deployment: str) -> LogRows:
    """The records of one Dockserver log (see the module docstring), before they become tables."""
    dialogs, rejects = parse_dialogs(path)
    if not dialogs and not rejects:
        size = path.stat().st_size
        rejects.append({"source_file": str(path), "position": "file", "kind": "file", "mission": "",
                        "reason": "empty file (0 bytes)" if size == 0 else
                        f"no surface dialog in {size} bytes (no 'Vehicle Name:' line): not a Dockserver log"})
    fixed = [d for d in dialogs if d.fix is not None]
    for d in dialogs:
        if d.fix is None:
            rejects.append({"source_file": str(path), "position": f"line {d.line}", "kind": "surfacing",
                            "reason": "dialog without a valid GPS Location fix", "mission": d.mission})
    fixed.sort(key=lambda d: (d.glider, d.fix[0]))
    groups: list[list[Dialog]] = []
    for d in fixed:
        g = groups[-1] if groups else None
        if g and g[0].glider == d.glider and abs(d.fix[0] - g[0].fix[0]) <= SAME_FIX_S:
            g.append(d)
        else:
            groups.append([d])
    rows = []
    sensor_rows = [(-1, d.mission, d.glider, n, name, units, value, age, d.time_s)  # dialogs without a fix
                   for d in dialogs if d.fix is None for n, name, units, value, age in d.sensors]
    for k, g in enumerate(groups):
        first = min(g, key=lambda d: d.line)
        mission = next((d.mission for d in g if d.mission), "")
        because = next((d.because for d in g if d.because), "")
        wpt = next((d.wpt for d in g if d.wpt), None)
        dr = next((d.dr for d in g if d.dr), None)
        sens = {name: value for d in sorted(g, key=lambda d: d.line) for _, name, _, value, _ in d.sensors}
        if wpt is None and np.isfinite(sens.get("c_wpt_lat", np.nan)) and np.isfinite(sens.get("c_wpt_lon", np.nan)):
            wpt = (_dec(sens["c_wpt_lat"]), _dec(sens["c_wpt_lon"]), np.nan, np.nan)
        for d in g:
            if d is not first:
                rejects.append({"source_file": str(path), "position": f"line {d.line}", "kind": "surfacing",
                                "reason": f"repeat of the dialog at line {first.line} (same fix)", "mission": mission})
            sensor_rows += [(k, mission, d.glider, n, name, units, value, age, d.time_s)
                            for n, name, units, value, age in d.sensors]
        t = pd.Timestamp(round(first.fix[0] * 1e9), tz="UTC")
        rows.append({
            "deployment": deployment, "glider": first.glider, "mission": mission or UNASSIGNED,
            "surfacing_id": k, "time_utc": t, "gps_lat_deg": first.fix[1], "gps_lon_deg": first.fix[2],
            "last_fix_time_utc": t, "last_fix_lat_deg": first.fix[1], "last_fix_lon_deg": first.fix[2], "n_fixes": 1,
            "dr_lat_deg": dr[0] if dr else np.nan, "dr_lon_deg": dr[1] if dr else np.nan,
            "wpt_lat_deg": wpt[0] if wpt else np.nan, "wpt_lon_deg": wpt[1] if wpt else np.nan,
            "wpt_range_m": wpt[2] if wpt else np.nan, "wpt_bearing_deg": wpt[3] if wpt else np.nan,
            **_firmware(sens, because),
            "because": _without_code(because), "source_kind": "dockserver", "source_file": str(path),
        })
    return LogRows(Path(path), rows, sensor_rows, rejects)


def log_frames(logs: Sequence[LogRows], deployment: str) -> tuple[pd.DataFrame, pd.DataFrame, np.ndarray, np.ndarray]:
    """The surfacings (SURFACINGS columns) and sensors (SENSORS columns) of the records of
    ``logs``, built as one table each (a fleet's archive holds thousands of small logs: frames
    built per log cost more than parsing them), and the index in ``logs`` of each row's log.
    ``surfacing_id`` numbers a log's surfacings: it is unique only with the log's index."""
    surf = finish_surfacings(pd.DataFrame([r for lr in logs for r in lr.surfacings],
                                          columns=[c for c in SURFACINGS.names if c != "dr_error_m"]))
    surf["current_correction"] = surf["current_correction"].astype("boolean")
    sensors = pd.DataFrame([r for lr in logs for r in lr.sensors], columns=list(_SENSOR_ROW))
    surf_log = np.repeat(np.arange(len(logs)), [len(lr.surfacings) for lr in logs])
    sens_log = np.repeat(np.arange(len(logs)), [len(lr.sensors) for lr in logs])
    sensors["mission"] = sensors["mission"].replace("", UNASSIGNED)
    sensors["deployment"] = deployment
    sensors["source_file"] = np.array([str(lr.path) for lr in logs] or [""], object)[sens_log]
    sensors["time_utc"] = utc_from_s(sensors["curr_s"] - sensors["age_s"].fillna(0.0))
    sensors.loc[sensors["age_s"].isna(), "time_utc"] = pd.NaT
    return surf, sensors[SENSORS.names], surf_log, sens_log


def parse_log(path: Path, deployment: str) -> LogParse:
    """Surfacings, sensors and rejects of one Dockserver log (see the module docstring)."""
    records = read_log(path, deployment)
    surf, sensors, _, _ = log_frames([records], deployment)
    return LogParse(surf, sensors, records.rejects)
