"""Slocum mission files: waypoint lists of ``goto_l*.ma`` (``<start:waypoints>``: lon before lat,
DDMM) and the settings of ``.mi`` (``sensor: name(units) value``) and ``.ma`` (``b_arg:``).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.geo import nmea_to_decimal
from pipeline.ingest.files import NUMBER_RE as _NUM
from pipeline.schema import SETTINGS, WAYPOINTS

_SETTING = re.compile(rf"^\s*(sensor|b_arg)\s*:\s*([A-Za-z_]\w*)\(([^()]*)\)\s+({_NUM})\s*(?:#.*)?$")
_BEHAVIOR = re.compile(r"^\s*behavior(?:_name)?\s*[:=]\s*([A-Za-z_]\w*)")
_WPT = re.compile(rf"^\s*({_NUM})\s+({_NUM})\s*(?:#.*)?$")


def parse_mission_file(path: Path, deployment: str) -> tuple[pd.DataFrame, pd.DataFrame, list[dict]]:
    """Waypoints (WAYPOINTS columns), settings (SETTINGS columns) and reject dicts of one .ma/.mi.

    Lines inside ``<start:waypoints>`` that are not two numbers, or not DDMM positions, and
    ``sensor:`` / ``b_arg:`` lines that do not parse are rejects; comments and blank lines are not
    records.
    """
    text = path.read_bytes().decode("utf-8", errors="replace")
    is_ma = path.suffix.lower() == ".ma" or path.name.lower() == "goto_list"
    behavior, in_wpts = "", False
    wpts: list[tuple[float, float]] = []
    settings: list[tuple[str, str, float, str]] = []
    rejects: list[dict] = []

    def rej(n: int, why: str) -> None:
        rejects.append({"mission": "", "source_file": str(path), "position": f"line {n}", "kind": "record", "reason": why})

    for n, line in enumerate(re.split(r"\r\n|\n|\r", text), start=1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        low = s.lower()
        if low.startswith("<start:waypoints>"):
            in_wpts = True
        elif low.startswith("<end:waypoints>"):
            in_wpts = False
        elif s.startswith("<"):
            continue
        elif in_wpts:
            m = _WPT.match(s)
            if not m:
                rej(n, "waypoint line is not 'lon lat' (two DDMM numbers)")
                continue
            lon, lat = (float(nmea_to_decimal(float(v))) for v in (m[1], m[2]))
            if not (np.isfinite(lat) and np.isfinite(lon) and abs(lat) <= 90 and abs(lon) <= 180):
                rej(n, "waypoint is not a DDMM position on Earth (the list is lon before lat)")
                continue
            wpts.append((lat, lon))
        elif (m := _BEHAVIOR.match(s)):
            behavior = m[1]
        elif (m := _SETTING.match(s)):
            settings.append(("" if m[1] == "sensor" else behavior, m[2], float(m[4]), m[3]))
        elif low.startswith(("sensor", "b_arg")):
            rej(n, "setting line is not 'name(units) value'")
    if not wpts and not settings and not rejects and not behavior:
        rejects.append({"mission": "", "source_file": str(path), "position": "file", "kind": "file",
                        "reason": "empty file (0 bytes)" if not text else "no waypoint list, setting or behavior: not a Slocum "
                        f"mission file ({len(text)} characters)"})
    wp = pd.DataFrame({
        "deployment": deployment, "source_file": str(path), "index": np.arange(len(wpts), dtype=np.int32),
        "lat_deg": [w[0] for w in wpts], "lon_deg": [w[1] for w in wpts],
    }) if (is_ma and wpts) else pd.DataFrame(columns=WAYPOINTS.names)
    st = pd.DataFrame(settings, columns=["behavior", "name", "value", "units"])
    st["deployment"] = deployment
    st["source_file"] = str(path)
    return wp[WAYPOINTS.names], st[SETTINGS.names], rejects
