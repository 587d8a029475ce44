"""OG1 1.0 (OceanGliders) trajectory NetCDF and IOOS Glider DAC depth-averaged current, per glider.

One file ``netcdf/<id>.nc`` per glider of a deployment, ``<id> = <glider>_<start>_R`` (OG1's
``<platform_serial>_<start_date>_<data_mode>``; the archive has no serial number, so the glider
name stands for it as the format allows). Its ``N_MEASUREMENTS`` records, in time order, are

* the glider's navigation records (``navigation/<m>.parquet``: TIME, LATITUDE,
  LONGITUDE, DEPTH, HEADING, PITCH, ROLL, WAYPOINT_*; empty for Dockserver-only archives), and
* its good GPS fixes (first and last of every surfacing: TIME_GPS, LATITUDE_GPS, LONGITUDE_GPS,
  also as TIME / LATITUDE / LONGITUDE with DEPTH 0, the glider being at the surface), the first
  one carrying the depth-averaged current the glider published there (WATERCURRENTS_U/V).

The replay's per-segment results lie along ``N_SEGMENTS`` (:data:`SEGMENT_VARS`): L, W, the end
fix, both aim points, both predicted surfacings, the UKF 3-sigma axes and the flags.

``netcdf/<glider>_depth_averaged_current.nc`` holds the same current in the IOOS Glider DAC
convention (``u, v, time_uv, lat_uv, lon_uv`` along ``time_uv``): the estimate published at a
surfacing is the mean over the dive that ended there, so it is placed at the middle (time and
position) of that dive, from the last fix before it to the first fix after it.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping
from pathlib import Path

import netCDF4
import numpy as np
import pandas as pd

from pipeline import __version__
from pipeline.errors import ExportError
from pipeline.io import atomic_path, netcdf_locked, read_table
from pipeline.layout import DeploymentLayout, dac_current_file, og1_file
from pipeline.ingest.firmware import published_current
from pipeline.schema import NAVIGATION, REPLAY, SURFACINGS, VOCABULARY, utc_ns

FILL = -9999.9
TIME_UNITS = "seconds since 1970-01-01T00:00:00Z"
#: what the archive does not record; override with ``metadata`` (CLI ``--attr key=value``)
DEFAULT_METADATA = {
    "contributor_name": "unknown (not recorded in the archive)",
    "contributor_email": "unknown",
    "contributor_role": "Principal Investigator",
    "contributor_role_vocabulary": "http://vocab.nerc.ac.uk/collection/W08/current/",
    "contributing_institutions": "unknown (not recorded in the archive)",
    "contributing_institutions_role": "Operator",
    "contributing_institutions_role_vocabulary": "http://vocab.nerc.ac.uk/collection/W08/current/",
    "institution": "unknown",
    "wmo_identifier": "",
}
#: REPLAY column -> (variable along N_SEGMENTS, CF units); long names from pipeline.schema
SEGMENT_VARS = {
    "segment_id": ("SEGMENT_ID", ""),
    "start_time_utc": ("SEGMENT_START_TIME", TIME_UNITS),
    "end_time_utc": ("SEGMENT_END_TIME", TIME_UNITS),
    "start_lat_deg": ("SEGMENT_START_LATITUDE", "degrees_north"),
    "start_lon_deg": ("SEGMENT_START_LONGITUDE", "degrees_east"),
    "wpt_lat_deg": ("SEGMENT_WAYPOINT_LATITUDE", "degrees_north"),
    "wpt_lon_deg": ("SEGMENT_WAYPOINT_LONGITUDE", "degrees_east"),
    "end_lat_deg": ("SEGMENT_END_LATITUDE", "degrees_north"),
    "end_lon_deg": ("SEGMENT_END_LONGITUDE", "degrees_east"),
    "water_vx_mps": ("SEGMENT_WATERCURRENTS_U", "m s-1"),
    "water_vy_mps": ("SEGMENT_WATERCURRENTS_V", "m s-1"),
    "aim_glider_lat_deg": ("AIM_GLIDER_LATITUDE", "degrees_north"),
    "aim_glider_lon_deg": ("AIM_GLIDER_LONGITUDE", "degrees_east"),
    "aim_ocean_lat_deg": ("AIM_OCEAN_LATITUDE", "degrees_north"),
    "aim_ocean_lon_deg": ("AIM_OCEAN_LONGITUDE", "degrees_east"),
    "pred_glider_lat_deg": ("PREDICTED_GLIDER_LATITUDE", "degrees_north"),
    "pred_glider_lon_deg": ("PREDICTED_GLIDER_LONGITUDE", "degrees_east"),
    "pred_ocean_lat_deg": ("PREDICTED_OCEAN_LATITUDE", "degrees_north"),
    "pred_ocean_lon_deg": ("PREDICTED_OCEAN_LONGITUDE", "degrees_east"),
    "actual_error_m": ("SURFACING_ERROR", "m"),
    "ukf_semi_major_m": ("UKF_SEMI_MAJOR", "m"),
    "ukf_semi_minor_m": ("UKF_SEMI_MINOR", "m"),
    "ukf_orientation_deg": ("UKF_ORIENTATION", "degrees"),
    "ukf_vertical_m": ("UKF_VERTICAL", "m"),
    "flags": ("SEGMENT_FLAGS", ""),
    "mission": ("SEGMENT_MISSION", ""),
}
_DOC = {c.name: c.doc for c in REPLAY.cols}


def _stamp(t: pd.Timestamp) -> str:
    return t.strftime("%Y%m%dT%H%M%S")


def _seconds(values) -> np.ndarray:
    t = utc_ns(values)
    out = t.astype("datetime64[ns]").astype(np.int64) / 1e9
    return np.where(np.isnat(t), np.nan, out)


def glider_tables(deployment_dir: Path, glider: str) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """(navigation, surfacings, replay) rows of one glider, time-ordered."""
    lay = DeploymentLayout(deployment_dir)
    surf = read_table(lay.table(SURFACINGS))
    surf = surf[surf["glider"] == glider].sort_values("time_utc", kind="stable").reset_index(drop=True)
    missions = sorted(set(surf["mission"]))
    navs = [read_table(p) for m in missions if (p := lay.part(NAVIGATION, m)).is_file()]
    nav = pd.concat([n for n in navs if len(n)] or [NAVIGATION.schema.empty_table().to_pandas()], ignore_index=True)
    reps = [read_table(p) for m in missions if (p := lay.replay(m)).is_file()]
    rep = pd.concat([r for r in reps if len(r)] or [REPLAY.schema.empty_table().to_pandas()], ignore_index=True)
    return (nav.sort_values("time_utc", kind="stable").reset_index(drop=True), surf,
            rep.sort_values("start_time_utc", kind="stable").reset_index(drop=True))


def measurements(nav: pd.DataFrame, surf: pd.DataFrame) -> pd.DataFrame:
    """The N_MEASUREMENTS records (OG1 names as columns, seconds since 1970 for times)."""
    cols = {VOCABULARY[f"navigation.{c}"].og1: nav[c].to_numpy(float) for c in
            ("lat_deg", "lon_deg", "depth_m", "heading_deg", "pitch_deg", "roll_deg", "wpt_lat_deg", "wpt_lon_deg")}
    recs = pd.DataFrame({"TIME": _seconds(nav["time_utc"]), **cols})
    fixes = []
    for t, lat, lon, first in (("time_utc", "gps_lat_deg", "gps_lon_deg", True),
                               ("last_fix_time_utc", "last_fix_lat_deg", "last_fix_lon_deg", False)):
        f = pd.DataFrame({"TIME": _seconds(surf[t]), "LATITUDE": surf[lat].to_numpy(float),
                          "LONGITUDE": surf[lon].to_numpy(float), "DEPTH": 0.0})
        f["TIME_GPS"], f["LATITUDE_GPS"], f["LONGITUDE_GPS"] = f["TIME"], f["LATITUDE"], f["LONGITUDE"]
        f["WAYPOINT_LATITUDE"] = surf["wpt_lat_deg"].to_numpy(float)
        f["WAYPOINT_LONGITUDE"] = surf["wpt_lon_deg"].to_numpy(float)
        if first:
            f["WATERCURRENTS_U"], f["WATERCURRENTS_V"] = published_current(surf)
        fixes.append(f[np.isfinite(f["TIME"]) & np.isfinite(f["LATITUDE"])])
    out = pd.concat([recs, *fixes], ignore_index=True)
    if len(surf):  # the last fix of a one-fix surfacing is its first fix: keep one record
        out = out.drop_duplicates(["TIME", "TIME_GPS", "LATITUDE_GPS", "LONGITUDE_GPS"], keep="first")
    return out.sort_values("TIME", kind="stable").reset_index(drop=True)


def _var(ds, name, dtype, dims, data, attrs: Mapping[str, object], fill=FILL):
    v = ds.createVariable(name, dtype, dims, fill_value=fill if dtype in ("f8", "i4") else None)
    attrs = dict(attrs)
    units = attrs.get("units")
    if units in ("degrees_north", "degrees_east"):  # CF 4.1/4.2: such a variable is a latitude / longitude
        attrs["standard_name"] = attrs.get("standard_name") or ("latitude" if units == "degrees_north" else "longitude")
    v.setncatts({k: val for k, val in attrs.items() if val != ""})
    if dims:
        v[:] = data
    elif dtype is str:
        v[0] = data
    else:
        v.assignValue(data)
    return v


_MEAS_ATTRS = {
    "TIME": ("Time elapsed since 1970-01-01T00:00:00Z", "TIME"),
    "LATITUDE": ("Latitude north (WGS84)", "LAT"),
    "LONGITUDE": ("longitude of each measurement and GPS location", "LON"),
    "DEPTH": ("Depth below surface of the water body (m_depth; 0 at GPS fixes)", "DEPTH"),
    "TIME_GPS": ("time of each GPS location", ""),
    "LATITUDE_GPS": ("latitude of each GPS location", ""),
    "LONGITUDE_GPS": ("longitude of each GPS location", ""),
    "HEADING": ("glider heading, clockwise from true north (m_heading)", "HEADING"),
    "PITCH": ("glider pitch, positive nose up (m_pitch)", "PITCH"),
    "ROLL": ("glider roll, positive starboard down (m_roll)", "ROLL"),
    "WAYPOINT_LATITUDE": ("latitude of the goal waypoint in force (c_wpt_lat)", "WAYPOINT_LATITUDE"),
    "WAYPOINT_LONGITUDE": ("longitude of the goal waypoint in force (c_wpt_lon)", "WAYPOINT_LONGITUDE"),
    "WATERCURRENTS_U": ("depth-averaged eastward current the glider published at the surfacing for the dive that "
                        "ended there (m_water_vx at the first fix, else its post-fix update)", ""),
    "WATERCURRENTS_V": ("depth-averaged northward current published at the surfacing (m_water_vy)", ""),
}
_VALID = {"TIME": (1e9, 4e9), "TIME_GPS": (1e9, 4e9), "LATITUDE": (-90.0, 90.0), "LATITUDE_GPS": (-90.0, 90.0),
          "LONGITUDE": (-180.0, 180.0), "LONGITUDE_GPS": (-180.0, 180.0), "DEPTH": (0.0, 10000.0)}


def _og1_vocab(name: str) -> dict[str, str]:
    for v in VOCABULARY.values():
        if v.og1 == name:
            return {"units": v.units, "standard_name": v.standard_name}
    raise KeyError(name)


@netcdf_locked
def write_og1(out_dir: Path, deployment: str, glider: str, nav: pd.DataFrame, surf: pd.DataFrame,
              rep: pd.DataFrame, metadata: Mapping[str, str] | None = None) -> Path:
    """Write one glider's OG1 1.0 trajectory file ``out_dir/<id>.nc`` (atomically; an older file of
    the glider with another start is removed). ``metadata``: global attributes (and
    ``wmo_identifier``) overriding :data:`DEFAULT_METADATA`."""
    meta = DEFAULT_METADATA | dict(metadata or {})
    rec = measurements(nav, surf)
    if rec.empty:
        raise ExportError(f"{deployment}/{glider}: no navigation record and no GPS fix to export")
    start = pd.Timestamp(rec["TIME"].iloc[0], unit="s", tz="UTC")
    end = pd.Timestamp(rec["TIME"].iloc[-1], unit="s", tz="UTC")
    path = og1_file(out_dir, glider, _stamp(start))
    ident = path.stem  # OG1's <platform>_<start>_<data mode>
    for stale in sorted(og1_file(out_dir, glider).parent.glob(og1_file(out_dir, glider).name)):
        if stale != path:
            stale.unlink()
    synthetic = bool(rep["ocean_synthetic"].any()) if len(rep) else False
    sources = ";".join(sorted(set(rep["ocean_source"].astype(str)))) if len(rep) else ""
    with atomic_path(path) as tmp, netCDF4.Dataset(tmp, "w", format="NETCDF4") as ds:
        ds.createDimension("N_MEASUREMENTS", None)
        ds.createDimension("N_SEGMENTS", len(rep))
        for name, (long_name, vocab) in _MEAS_ATTRS.items():
            data = rec[name].to_numpy(float) if name in rec else np.full(len(rec), np.nan)
            data = np.where(np.isfinite(data), data, FILL)
            attrs = {"long_name": long_name, **_og1_vocab(name)}
            if name in ("TIME", "TIME_GPS"):
                attrs |= {"calendar": "gregorian"}
                data = np.where(data == FILL, -1.0, data)
            lo_hi = _VALID.get(name)
            if lo_hi:
                attrs |= {"valid_min": lo_hi[0], "valid_max": lo_hi[1]}
            if vocab:
                attrs["vocabulary"] = f"http://vocab.nerc.ac.uk/collection/OG1/current/{vocab}/"
            if name == "DEPTH":
                attrs["positive"] = "down"
            if name not in ("TIME", "LATITUDE", "LONGITUDE"):
                attrs["coordinates"] = "TIME LATITUDE LONGITUDE DEPTH"
            _var(ds, name, "f8", ("N_MEASUREMENTS",), data, attrs, fill=-1.0 if name.startswith("TIME") else FILL)
        _var(ds, "TRAJECTORY", str, (), ident.removesuffix("_R"), {"cf_role": "trajectory_id", "long_name": "trajectory name"})
        _var(ds, "PLATFORM_MODEL", str, (), "Teledyne Webb Research Slocum glider",
             {"long_name": "model of the glider",
              "platform_model_vocabulary": "http://vocab.nerc.ac.uk/collection/B76/current/"})
        _var(ds, "PLATFORM_SERIAL_NUMBER", str, (), glider, {"long_name": "glider serial number (the glider name: "
                                                                       "the archive has no serial)"})
        _var(ds, "PLATFORM_NAME", str, (), glider, {"long_name": "Local or nickname of the glider"})
        _var(ds, "WMO_IDENTIFIER", str, (), meta.pop("wmo_identifier"), {"long_name": "wmo id"})
        first = surf.iloc[0] if len(surf) else None
        dep_t = _seconds([first["time_utc"]])[0] if first is not None else rec["TIME"].iloc[0]
        _var(ds, "DEPLOYMENT_TIME", "f8", (), dep_t, {"long_name": "date of deployment (first good GPS fix)",
                                                      "standard_name": "time", "calendar": "gregorian",
                                                      "units": TIME_UNITS})
        for name, col in (("DEPLOYMENT_LATITUDE", "gps_lat_deg"), ("DEPLOYMENT_LONGITUDE", "gps_lon_deg")):
            val = float(first[col]) if first is not None else FILL
            _var(ds, name, "f8", (), val, {"long_name": f"{name.split('_')[1].lower()} of deployment (first good GPS fix)",
                                           "units": "degrees_north" if "LAT" in name else "degrees_east"})
        for col, (name, units) in SEGMENT_VARS.items():
            raw = rep[col]
            if units == TIME_UNITS:
                data, dtype = np.nan_to_num(_seconds(raw), nan=-1.0), "f8"
            elif REPLAY.schema.field(col).type in (REPLAY.schema.field("segment_id").type,):
                data, dtype = raw.to_numpy(np.int32), "i4"
            elif col in ("flags", "mission"):
                data, dtype = np.asarray(raw.astype(str), dtype=object), str
            else:
                data, dtype = np.where(np.isfinite(raw.to_numpy(float)), raw.to_numpy(float), FILL), "f8"
            attrs = {"long_name": _DOC[col], "units": units}
            if units == TIME_UNITS:
                attrs["calendar"] = "gregorian"
            _var(ds, name, dtype, ("N_SEGMENTS",), data, attrs, fill=-1.0 if units == TIME_UNITS else
                 (-9999 if dtype == "i4" else FILL))
        ds.setncatts({
            "title": f"OceanGliders trajectory file: {glider} of deployment {deployment}, with its glider-replay "
                     "results per dive segment",
            "platform": "sub-surface gliders",
            "platform_vocabulary": "http://vocab.nerc.ac.uk/collection/L06/current/27/",
            "id": ident,
            "naming_authority": "glider-replay",
            "internal_mission_identifier": deployment,
            "comment": "Navigation records and GPS fixes of the Slocum archive; per-segment aim points, predicted "
                       f"surfacings and UKF 3-sigma axes replayed against ocean source '{sources}'"
                       + (" (SYNTHETIC ocean: the project's generator)" if synthetic else ""),
            "rtqc_method": "No QC applied",
            "rtqc_method_doi": "n/a",
            "start_date": _stamp(start),
            "date_created": _stamp(pd.Timestamp.now(tz="UTC")),
            "time_coverage_start": _stamp(start),
            "time_coverage_end": _stamp(end),
            "geospatial_lat_min": float(np.nanmin(rec["LATITUDE"])),
            "geospatial_lat_max": float(np.nanmax(rec["LATITUDE"])),
            "geospatial_lon_min": float(np.nanmin(rec["LONGITUDE"])),
            "geospatial_lon_max": float(np.nanmax(rec["LONGITUDE"])),
            "geospatial_vertical_min": float(np.nanmin(rec["DEPTH"])),
            "geospatial_vertical_max": float(np.nanmax(rec["DEPTH"])),
            "ocean_synthetic": str(synthetic).lower(),
            "source": f"glider-replay {__version__}",
            "history": f"{_stamp(pd.Timestamp.now(tz='UTC'))} written by glider-replay {__version__} "
                       "(python -m pipeline export --format og1)",
            "featureType": "trajectory",
            "Conventions": "CF-1.8, ACDD-1.3, OG-1.0",
        } | meta)
    return path


@netcdf_locked
def write_dac_current(path: Path, glider: str, surf: pd.DataFrame) -> Path:
    """Write one glider's depth-averaged currents in the IOOS Glider DAC ``u, v, time_uv, lat_uv,
    lon_uv`` convention (one value per surfacing with a published current and a previous dive)."""
    rows = []
    for _, s in surf.groupby("mission", sort=False):
        s = s.sort_values("surfacing_id")
        prev, cur = s.iloc[:-1].reset_index(drop=True), s.iloc[1:].reset_index(drop=True)
        t0, t1 = _seconds(prev["last_fix_time_utc"]), _seconds(cur["time_utc"])
        u, v = published_current(cur)
        rows.append(pd.DataFrame({
            "time_uv": (t0 + t1) / 2,
            "lat_uv": (prev["last_fix_lat_deg"].to_numpy(float) + cur["gps_lat_deg"].to_numpy(float)) / 2,
            "lon_uv": (prev["last_fix_lon_deg"].to_numpy(float) + cur["gps_lon_deg"].to_numpy(float)) / 2,
            "u": u, "v": v}))
    uv = pd.concat(rows, ignore_index=True) if rows else pd.DataFrame(columns=["time_uv", "lat_uv", "lon_uv", "u", "v"])
    uv = uv[np.isfinite(uv["u"].astype(float)) & np.isfinite(uv["time_uv"].astype(float))].sort_values("time_uv")
    attrs = {
        "time_uv": {"long_name": "Depth-Averaged Time", "standard_name": "time", "units": TIME_UNITS,
                    "calendar": "standard", "axis": "T", "observation_type": "calculated",
                    "comment": "middle of the dive (last fix before it to first fix after it)"},
        "lat_uv": {"long_name": "Depth-Averaged Latitude", "standard_name": "latitude", "units": "degrees_north",
                   "axis": "Y", "valid_min": -90.0, "valid_max": 90.0, "observation_type": "calculated"},
        "lon_uv": {"long_name": "Depth-Averaged Longitude", "standard_name": "longitude", "units": "degrees_east",
                   "axis": "X", "valid_min": -180.0, "valid_max": 180.0, "observation_type": "calculated"},
        "u": {"long_name": "Depth-Averaged Eastward Sea Water Velocity", "standard_name": "eastward_sea_water_velocity",
              "units": "m s-1", "valid_min": -10.0, "valid_max": 10.0, "observation_type": "calculated",
              "source_sensor": "m_water_vx", "coordinates": "time_uv lat_uv lon_uv"},
        "v": {"long_name": "Depth-Averaged Northward Sea Water Velocity",
              "standard_name": "northward_sea_water_velocity", "units": "m s-1", "valid_min": -10.0, "valid_max": 10.0,
              "observation_type": "calculated", "source_sensor": "m_water_vy", "coordinates": "time_uv lat_uv lon_uv"},
    }
    with atomic_path(path) as tmp, netCDF4.Dataset(tmp, "w", format="NETCDF4") as ds:
        ds.createDimension("time_uv", len(uv))
        for name, a in attrs.items():
            _var(ds, name, "f8", ("time_uv",), uv[name].to_numpy(float), a, fill=None if name == "time_uv" else -999.0)
        ds.setncatts({"title": f"Depth-averaged currents of glider {glider} (IOOS Glider DAC u/v convention)",
                      "Conventions": "CF-1.8",
                      "history": f"{_stamp(pd.Timestamp.now(tz='UTC'))} written by glider-replay {__version__}",
                      "platform_type": "Slocum Glider", "source": f"glider-replay {__version__}"})
    return path


def gliders(deployment_dir: Path) -> list[str]:
    """Gliders with surfacings in the deployment, sorted."""
    surf = read_table(DeploymentLayout(deployment_dir).table(SURFACINGS))
    return sorted(set(surf["glider"].astype(str)))


def export_og1(deployment_dir: Path, gliders_: Collection[str] | None = None,
               metadata: Mapping[str, str] | None = None) -> list[Path]:
    """Write ``netcdf/<id>.nc`` (OG1 1.0) and ``netcdf/<glider>_depth_averaged_current.nc`` per
    glider of the deployment (all when ``gliders_`` is None); returns their paths.

    Raises
    ------
    ExportError
        No surfacings table, or a glider with nothing to export.
    """
    d = Path(deployment_dir)
    lay = DeploymentLayout(d)
    if not lay.table(SURFACINGS).is_file():
        raise ExportError(f"{lay.table(SURFACINGS)}: not found; run `python -m pipeline ingest` first")
    out: list[Path] = []
    for glider in sorted(gliders_) if gliders_ is not None else gliders(d):
        nav, surf, rep = glider_tables(d, glider)
        out.append(write_og1(lay.netcdf_dir, d.name, glider, nav, surf, rep, metadata))
        out.append(write_dac_current(dac_current_file(lay.netcdf_dir, glider), glider, surf))
    return out
