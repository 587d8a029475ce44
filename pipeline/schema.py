"""Parquet schemas of every table the pipeline writes: one source of truth.

Each column carries its unit and meaning in the field metadata; ``docs/schema.md`` is
rendered from here (``python -m pipeline.schema > docs/schema.md``; a test keeps them equal).
Times are ``timestamp[ns, UTC]``; latitudes/longitudes are decimal degrees (WGS84).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
import pyarrow as pa

UTC = pa.timestamp("ns", tz="UTC")
F64, I32, I64, STR, BOOL = pa.float64(), pa.int32(), pa.int64(), pa.string(), pa.bool_()


def utc_ns(values) -> np.ndarray:
    """UTC times (a tz-aware or naive-UTC column, or ISO 8601 strings) as naive numpy
    datetime64[ns] in UTC, the form the samplers and writers take."""
    return pd.to_datetime(pd.Series(values), utc=True).dt.tz_localize(None).to_numpy("datetime64[ns]")


@dataclass(frozen=True)
class Col:
    name: str
    type: pa.DataType
    unit: str
    doc: str


@dataclass(frozen=True)
class Table:
    name: str
    path: str
    doc: str
    cols: tuple[Col, ...]

    @property
    def schema(self) -> pa.Schema:
        return pa.schema(
            [pa.field(c.name, c.type, metadata={"unit": c.unit, "doc": c.doc}) for c in self.cols]
        )

    @property
    def names(self) -> list[str]:
        return [c.name for c in self.cols]


_ID = (
    Col("deployment", STR, "", "deployment name (catalog descriptor or --deployment)"),
    Col("glider", STR, "", "glider name (Vehicle Name, or the file-name prefix)"),
    Col("mission", STR, "", "mission id: <glider>-<year>-<yday>-<mission> (Slocum file names / MissionNum)"),
)

SURFACINGS = Table(
    "surfacings",
    "surfacings.parquet",
    "One row per surfacing (a stay at the surface with at least one good GPS fix), ordered in time.",
    _ID
    + (
        Col("surfacing_id", I32, "", "0-based index of the surfacing within its mission, in time order"),
        Col("time_utc", UTC, "UTC", "time of the first good GPS fix of the surfacing"),
        Col("gps_lat_deg", F64, "deg", "latitude of the first good GPS fix (end of the previous dive)"),
        Col("gps_lon_deg", F64, "deg", "longitude of the first good GPS fix"),
        Col("last_fix_time_utc", UTC, "UTC", "time of the last good GPS fix before the next dive (L)"),
        Col("last_fix_lat_deg", F64, "deg", "latitude of the last good GPS fix before the next dive (L)"),
        Col("last_fix_lon_deg", F64, "deg", "longitude of the last good GPS fix before the next dive (L)"),
        Col("n_fixes", I32, "", "number of good GPS fixes in this surfacing"),
        Col("dr_lat_deg", F64, "deg", "dead-reckoned latitude on arrival at the surface (NaN when not logged)"),
        Col("dr_lon_deg", F64, "deg", "dead-reckoned longitude on arrival at the surface (NaN when not logged)"),
        Col("wpt_lat_deg", F64, "deg", "goal waypoint the glider will steer to on the NEXT dive (c_wpt_lat / dialog Waypoint)"),
        Col("wpt_lon_deg", F64, "deg", "goal waypoint longitude for the next dive"),
        Col("wpt_range_m", F64, "m", "range to the waypoint as printed in the surface dialog (NaN when none)"),
        Col("wpt_bearing_deg", F64, "deg", "bearing to the waypoint as printed in the surface dialog (NaN when none)"),
        Col("water_vx_mps", F64, "m/s", "eastward depth-averaged current in force for the NEXT dive (the firmware's m_water_vx after the "
                                        "post-fix update, else as water_v_source says; NaN when none)"),
        Col("water_vy_mps", F64, "m/s", "northward depth-averaged current in force for the next dive (m_water_vy; NaN when none)"),
        Col("water_v_source", STR, "", "where water_v* came from: postfix | logged_in_dive | first_fix | carried | dialog | none "
                                       "(docs/ingest.md)"),
        Col("first_fix_water_vx_mps", F64, "m/s", "eastward current the glider computed at the first fix (x_dr_state 2 -> 3): its "
                                                  "estimate over the segment that just ended; NaN when not logged"),
        Col("first_fix_water_vy_mps", F64, "m/s", "northward current computed at the first fix; NaN when not logged"),
        Col("current_correction", BOOL, "", "u_use_current_correction in force at the next dive's start (null when not logged)"),
        Col("current_correction_source", STR, "", "binary | dialog | none"),
        Col("avg_speed_mps", F64, "m/s", "m_avg_speed in force at the next dive's start (the speed the firmware divides by; NaN when not logged)"),
        Col("avg_speed_source", STR, "", "binary | dialog | none"),
        Col("surface_reason", STR, "", "why the glider surfaced here: waypoint | timer | yo_count | science | mission_end | abort | unknown"),
        Col("surface_reason_source", STR, "", "dialog | x_hit_a_waypoint | last_surfacing | none (docs/ingest.md)"),
        Col("dr_error_m", F64, "m", "dead-reckoning error on arrival: geodesic |first fix - DR position| (NaN when no DR position)"),
        Col("because", STR, "", "surfacing reason when known (dialog 'Because:'), else empty"),
        Col("source_kind", STR, "", "slocum | dockserver"),
        Col("source_file", STR, "", "input file the surfacing was read from (first fix)"),
    ),
)

SEGMENTS = Table(
    "segments",
    "segments.parquet",
    "One row per dive segment between two consecutive surfacings of one mission.",
    _ID
    + (
        Col("segment_id", I32, "", "0-based index within the mission; the segment starts at surfacing_id = segment_id"),
        Col("start_surfacing_id", I32, "", "surfacing the segment dives from"),
        Col("end_surfacing_id", I32, "", "surfacing the segment ends at"),
        Col("start_time_utc", UTC, "UTC", "time of L, the last good fix before the dive"),
        Col("end_time_utc", UTC, "UTC", "time of the first good fix after surfacing"),
        Col("start_lat_deg", F64, "deg", "L: last good fix before the dive, latitude"),
        Col("start_lon_deg", F64, "deg", "L: last good fix before the dive, longitude"),
        Col("wpt_lat_deg", F64, "deg", "W: goal waypoint of this dive, latitude"),
        Col("wpt_lon_deg", F64, "deg", "W: goal waypoint of this dive, longitude"),
        Col("end_lat_deg", F64, "deg", "first good fix after surfacing, latitude"),
        Col("end_lon_deg", F64, "deg", "first good fix after surfacing, longitude"),
        Col("water_vx_mps", F64, "m/s", "eastward current in force at the dive (its start surfacing's); NaN when none"),
        Col("water_vy_mps", F64, "m/s", "northward current in force at the dive; NaN when none"),
        Col("water_v_source", STR, "", "where water_v* came from (the start surfacing's water_v_source)"),
        Col("realised_water_vx_mps", F64, "m/s", "eastward current the glider estimated over this segment at its end surfacing: the "
                                                 "first-fix value, else that surfacing's own post-fix or dialog value (not a "
                                                 "carried one); NaN when none"),
        Col("realised_water_vy_mps", F64, "m/s", "northward realised current (as realised_water_vx_mps)"),
        Col("current_correction", BOOL, "", "u_use_current_correction in force at the dive (null: not logged). In replay rows: "
                                            "the value the on-board aim used (logged, else the mission files, else the default)"),
        Col("current_correction_source", STR, "", "binary | dialog | none; in replay rows also mission_file | default | config "
                                                   "([replay] current_correction forced it)"),
        Col("avg_speed_mps", F64, "m/s", "the firmware's m_avg_speed in force at the dive, else the previous dive's through-water "
                                         "speed (NaN when neither)"),
        Col("avg_speed_source", STR, "", "binary | dialog | previous_segment | none"),
        Col("is_dive", BOOL, "", "the glider was under water (x_dr_state = 1 logged, else the depth criterion of docs/ingest.md); "
                                 "false: flagged not_a_dive and out of Tables 1-3"),
        Col("dive_source", STR, "", "x_dr_state | depth | unknown (no depth: kept as a dive)"),
        Col("underwater_s", F64, "s", "time under water (x_dr_state = 1 span, else the span below the dive depth; NaN when not a dive)"),
        Col("end_dr_lat_deg", F64, "deg", "DR position on arrival at the end surfacing, latitude (NaN when not logged)"),
        Col("end_dr_lon_deg", F64, "deg", "DR position on arrival, longitude"),
        Col("dr_error_m", F64, "m", "dead-reckoning error on arrival: |end fix - DR position| (the end surfacing's dr_error_m)"),
        Col("surface_reason", STR, "", "why the glider surfaced at the end of this segment (the end surfacing's surface_reason)"),
        Col("max_depth_m", F64, "m", "deepest m_depth recorded during the dive (NaN when the data has no depth)"),
        Col("pitch_dive_deg", F64, "deg", "median measured pitch while descending (negative nose down; NaN when not logged)"),
        Col("pitch_climb_deg", F64, "deg", "median measured pitch while climbing (NaN when not logged)"),
        Col("heading_deg", F64, "deg", "circular mean of the measured heading during the dive, clockwise from true north (NaN when not logged)"),
        Col("speed_mps", F64, "m/s", "mean measured horizontal through-water speed (m_speed) during the dive (NaN when not logged)"),
        Col("duration_s", F64, "s", "end_time_utc - start_time_utc"),
        Col("range_wpt_m", F64, "m", "geodesic distance from L to W"),
    ),
)

REJECTS = Table(
    "rejects",
    "rejects.parquet",
    "Every input file or record that was not used, with where it was and why.",
    (
        Col("deployment", STR, "", "deployment name"),
        Col("mission", STR, "", "mission id when known, else empty"),
        Col("source_file", STR, "", "input file"),
        Col("position", STR, "", "where in the file: 'file', 'line N', 'record N', 'time <iso>'"),
        Col("kind", STR, "", "file | surfacing | fix | segment | record"),
        Col("reason", STR, "", "why it was not used"),
    ),
)

SENSORS = Table(
    "sensors",
    "sensors.parquet",
    "Sensor values in long format: every 'sensor:name(units)=value N secs ago' line of the Dockserver "
    "surface dialogs, and every m_water_vx/vy update of the Slocum binaries (line 0, age_s 0).",
    _ID
    + (
        Col("surfacing_id", I32, "", "surfacing the dialog belongs to (-1 when it could not be matched)"),
        Col("source_file", STR, "", "log file"),
        Col("line", I32, "", "1-based line number in the log; 0 for values read from a Slocum binary"),
        Col("sensor", STR, "", "sensor name, e.g. m_water_vx"),
        Col("units", STR, "", "units as printed, e.g. m/s"),
        Col("value", F64, "(units)", "value; NaN for the 'no value' markers"),
        Col("age_s", F64, "s", "'N secs ago' (NaN for 1e+308; 0 for binary values)"),
        Col("time_utc", UTC, "UTC", "Curr Time of the dialog minus age_s (binary: the record's m_present_time)"),
    ),
)

WAYPOINTS = Table(
    "waypoints",
    "waypoints.parquet",
    "Planned waypoints of the mission files (goto_l*.ma <start:waypoints>), in list order.",
    (
        Col("deployment", STR, "", "deployment name"),
        Col("source_file", STR, "", "mission file (.ma)"),
        Col("index", I32, "", "0-based order in the waypoint list"),
        Col("lat_deg", F64, "deg", "latitude (converted from DDMM)"),
        Col("lon_deg", F64, "deg", "longitude (converted from DDMM; the file lists lon before lat)"),
    ),
)

SETTINGS = Table(
    "settings",
    "settings.parquet",
    "Sensor settings of the mission files (.mi 'sensor:' lines and behaviour arguments of .ma).",
    (
        Col("deployment", STR, "", "deployment name"),
        Col("source_file", STR, "", "mission file"),
        Col("behavior", STR, "", "behaviour name for .ma arguments (e.g. goto_list), empty for .mi sensors"),
        Col("name", STR, "", "sensor or argument name, e.g. u_use_current_correction"),
        Col("value", F64, "(units)", "numeric value"),
        Col("units", STR, "", "units as written"),
    ),
)

NAVIGATION = Table(
    "navigation",
    "navigation/<mission>.parquet",
    "The glider's navigation records of the Slocum flight binaries (one row per record with any of "
    "m_lat, m_lon, m_depth, m_heading, m_pitch, m_roll), converted; empty for Dockserver-only missions.",
    _ID
    + (
        Col("time_utc", UTC, "UTC", "record time (m_present_time)"),
        Col("lat_deg", F64, "deg", "dead-reckoned / fixed position the glider held, latitude (m_lat; NaN when not updated)"),
        Col("lon_deg", F64, "deg", "longitude (m_lon; NaN when not updated)"),
        Col("depth_m", F64, "m", "depth (m_depth, positive down; NaN when not updated)"),
        Col("heading_deg", F64, "deg", "heading clockwise from true north, [0, 360) (m_heading; NaN when not updated)"),
        Col("pitch_deg", F64, "deg", "pitch, positive nose up (m_pitch; NaN when not updated)"),
        Col("roll_deg", F64, "deg", "roll, positive starboard down (m_roll; NaN when not updated)"),
        Col("wpt_lat_deg", F64, "deg", "goal waypoint in force, latitude (c_wpt_lat held since its last update; NaN before)"),
        Col("wpt_lon_deg", F64, "deg", "goal waypoint in force, longitude (c_wpt_lon held)"),
        Col("source_file", STR, "", "binary the record was read from"),
    ),
)

STEERING = Table(
    "steering",
    "steering.parquet",
    "What the heading controller saw at every underwater c_heading record of the Slocum flight binaries "
    "(x_dr_state = 1), each input held from its last update: the commanded heading and what the firmware "
    "computes it from. Empty where c_heading is not logged (most sbd files).",
    _ID
    + (
        Col("segment_id", I32, "", "segment the record lies in (between its L and its end fix)"),
        Col("time_utc", UTC, "UTC", "record time"),
        Col("c_heading_deg", F64, "deg", "heading the controller commanded, clockwise from north (c_heading)"),
        Col("x_lmc_m", F64, "m", "dead-reckoned position in local mission coordinates, east (m_x_lmc; NaN when not logged)"),
        Col("y_lmc_m", F64, "m", "dead-reckoned position in LMC, north (m_y_lmc)"),
        Col("wpt_x_lmc_m", F64, "m", "goal waypoint in LMC, east (c_wpt_x_lmc)"),
        Col("wpt_y_lmc_m", F64, "m", "goal waypoint in LMC, north (c_wpt_y_lmc)"),
        Col("lat_deg", F64, "deg", "dead-reckoned position, latitude (m_lat)"),
        Col("lon_deg", F64, "deg", "dead-reckoned position, longitude (m_lon)"),
        Col("wpt_lat_deg", F64, "deg", "goal waypoint, latitude (c_wpt_lat)"),
        Col("wpt_lon_deg", F64, "deg", "goal waypoint, longitude (c_wpt_lon)"),
        Col("water_vx_mps", F64, "m/s", "current estimate in force, east (m_water_vx)"),
        Col("water_vy_mps", F64, "m/s", "current estimate in force, north (m_water_vy)"),
        Col("avg_speed_mps", F64, "m/s", "the firmware's average speed (m_avg_speed)"),
        Col("current_correction", BOOL, "", "u_use_current_correction (null when not logged)"),
    ),
)

_REPLAY_EXTRA = (
    Col("aim_glider_lat_deg", F64, "deg", "A_glider: the on-board aiming point, latitude"),
    Col("aim_glider_lon_deg", F64, "deg", "A_glider: the on-board aiming point, longitude"),
    Col("aim_ocean_lat_deg", F64, "deg", "A_ocean (A_ROMS in the paper): ocean-model aiming point, latitude"),
    Col("aim_ocean_lon_deg", F64, "deg", "A_ocean: ocean-model aiming point, longitude"),
    Col("range_glider_m", F64, "m", "range from L to A_glider"),
    Col("bearing_glider_deg", F64, "deg", "bearing from L to A_glider, clockwise from true north"),
    Col("range_ocean_m", F64, "m", "range from L to A_ocean"),
    Col("bearing_ocean_deg", F64, "deg", "bearing from L to A_ocean"),
    Col("bearing_wpt_deg", F64, "deg", "bearing from L to W (range_wpt_m is the segment column)"),
    Col("pred_glider_lat_deg", F64, "deg", "predicted surfacing flying towards A_glider through the ocean model, latitude"),
    Col("pred_glider_lon_deg", F64, "deg", "predicted surfacing flying towards A_glider, longitude"),
    Col("pred_ocean_lat_deg", F64, "deg", "predicted surfacing flying towards A_ocean through the ocean model, latitude"),
    Col("pred_ocean_lon_deg", F64, "deg", "predicted surfacing flying towards A_ocean, longitude"),
    Col("pred_glider_miss_m", F64, "m", "|predicted surfacing (A_glider) - W|"),
    Col("ocean_miss_m", F64, "m", "|F(A) - W| of the last flight of the A_ocean solver (pipeline.glider.solver)"),
    Col("ocean_iterations", I32, "", "flights the A_ocean solver flew"),
    Col("flight_time_ocean_s", F64, "s", "T(A_ocean) = |A_ocean - L| / U"),
    Col("actual_error_m", F64, "m", "actual surfacing error |end fix - W|"),
    Col("heading_offset_deg", F64, "deg", "bearing_glider_deg (the paper-form aim from L) - the c_heading the glider commanded at "
                                          "its first underwater record, wrapped to [-180, 180) (NaN where c_heading is not logged)"),
    Col("heading_residual_rms_deg", F64, "deg", "RMS over the dive's underwater records of c_heading - the replayed heading "
                                                "controller (pipeline.glider.steering), wrapped (NaN: c_heading not logged)"),
    Col("heading_residual_max_deg", F64, "deg", "largest |c_heading - controller| over the dive's underwater records"),
    Col("heading_residual_n", I32, "", "underwater c_heading records compared"),
    Col("speed_used_mps", F64, "m/s", "horizontal through-water speed U of the ocean-model aim and the flights"),
    Col("pitch_used_deg", F64, "deg", "dive/climb pitch magnitude used by the replay"),
    Col("max_depth_used_m", F64, "m", "yo depth used by the replay"),
    Col("onboard_speed_mps", F64, "m/s", "speed U the on-board aim A_glider divided by (avg_speed_mps unless [replay] "
                                         "onboard_speed = 'constant' or it is unknown: then speed_mps)"),
    Col("ukf_semi_major_m", F64, "m", "UKF 3-sigma horizontal ellipse at the surfacing, semi-major axis"),
    Col("ukf_semi_minor_m", F64, "m", "UKF 3-sigma ellipse, semi-minor axis"),
    Col("ukf_orientation_deg", F64, "deg", "UKF ellipse major-axis direction, clockwise from true north, [0, 180)"),
    Col("ukf_area_m2", F64, "m^2", "UKF 3-sigma ellipse area (pi a b)"),
    Col("ukf_vertical_m", F64, "m", "UKF 3-sigma vertical position uncertainty at the surfacing"),
    Col("ukf_bearing_error_deg", F64, "deg", "atan(ukf_semi_major_m / range_ocean_m): the worst bearing error seen from L "
                                             "(the paper's 16.7 deg = atan(600 / 2000))"),
    Col("dr_ukf_semi_major_m", F64, "m", "UKF 3-sigma ellipse of the dive as flown (through-water length onboard_speed_mps x "
                                         "underwater_s along L -> DR position), semi-major axis, centred on the DR position"),
    Col("dr_ukf_semi_minor_m", F64, "m", "that ellipse's semi-minor axis"),
    Col("dr_ukf_orientation_deg", F64, "deg", "that ellipse's major-axis direction, clockwise from true north, [0, 180)"),
    Col("dr_error_mahalanobis", F64, "", "Mahalanobis distance of the end fix from the DR position in that ellipse's covariance "
                                         "(3 = on the 3-sigma ellipse; NaN when no DR position or not a dive)"),
    Col("dr_error_in_3sigma", BOOL, "", "dr_error_mahalanobis <= 3 (null when NaN)"),
    Col("ocean_source", STR, "", "name of the ocean source the aiming used"),
    Col("ocean_synthetic", BOOL, "", "true when the ocean source is the project's synthetic generator"),
    Col("flags", STR, "", "';'-separated flags: not_converged, outside_ocean, no_current_estimate, no_waypoint ... (empty = clean)"),
)

REPLAY = Table(
    "replay",
    "replay/<mission>.parquet",
    "One row per segment with both aiming points, predictions and the UKF bound (the segment columns first).",
    SEGMENTS.cols + _REPLAY_EXTRA,
)

TRACKS = Table(
    "tracks",
    "tracks/<mission>.parquet",
    "The replayed flight towards A_ocean through the ocean model, sampled along each segment's sawtooth.",
    (
        Col("deployment", STR, "", "deployment name"),
        Col("mission", STR, "", "mission id"),
        Col("segment_id", I32, "", "segment the sample belongs to"),
        Col("time_utc", UTC, "UTC", "sample time"),
        Col("lat_deg", F64, "deg", "latitude of the predicted position"),
        Col("lon_deg", F64, "deg", "longitude of the predicted position"),
        Col("depth_m", F64, "m", "depth of the sawtooth (positive down)"),
        Col("u_east_mps", F64, "m/s", "model current east at the sample"),
        Col("v_north_mps", F64, "m/s", "model current north at the sample"),
    ),
)

AIMS = Table(
    "aims",
    "aims/<mission>.parquet",
    "One row per segment and registered aiming method (pipeline.aiming): its aim point and how it would have done "
    "in the segment's realised current (docs/aiming.md).",
    _ID
    + (
        Col("segment_id", I32, "", "segment"),
        Col("method", STR, "", "aiming method: glider | ocean | persistence | tidal | fleet | hybrid | oracle | (registered)"),
        Col("status", STR, "", "ok | no_solution | aim_beyond_max_dive | not_converged | no_forecast | not_aimed; the aim is "
                               "NaN unless ok"),
        Col("aim_lat_deg", F64, "deg", "aim point A, latitude"),
        Col("aim_lon_deg", F64, "deg", "aim point A, longitude"),
        Col("range_m", F64, "m", "range from L to A"),
        Col("bearing_deg", F64, "deg", "bearing from L to A, clockwise from true north"),
        Col("flight_time_s", F64, "s", "T = |A - L| / speed_mps: the planned flight"),
        Col("speed_mps", F64, "m/s", "through-water speed the method aimed with"),
        Col("forecast_vx_mps", F64, "m/s", "the constant current the method believed, east (hybrid: the bias it added to the "
                                           "model; NaN for the ocean model)"),
        Col("forecast_vy_mps", F64, "m/s", "the constant current the method believed, north"),
        Col("pred_lat_deg", F64, "deg", "surfacing of its last flight through its field (NaN for constant-current methods)"),
        Col("pred_lon_deg", F64, "deg", "surfacing of its last flight, longitude"),
        Col("flights", I32, "", "flights the solver flew (0 for closed forms)"),
        Col("realised_lat_deg", F64, "deg", "where the glider lands aiming at A for T in the segment's realised current "
                                            "(depth-uniform): A + v_realised T, latitude"),
        Col("realised_lon_deg", F64, "deg", "that landing, longitude"),
        Col("realised_miss_m", F64, "m", "|realised landing - W| (NaN without an aim or a realised current)"),
    ),
)

FORECASTS = Table(
    "forecasts",
    "forecasts/<mission>.parquet",
    "Deployment-level current forecasts per segment (tidal fit, fleet objective analysis), causal: each uses only "
    "currents realised before the segment's dive (pipeline.aiming.forecasts).",
    _ID
    + (
        Col("segment_id", I32, "", "segment"),
        Col("method", STR, "", "tidal | fleet"),
        Col("water_vx_mps", F64, "m/s", "forecast depth-averaged current over the dive, east (NaN: none)"),
        Col("water_vy_mps", F64, "m/s", "forecast current, north"),
        Col("n_used", I32, "", "observations (tidal) or gliders (fleet) the forecast used"),
    ),
)

REPORT_TABLES = Table(
    "report_tables",
    "reports/tables.csv",
    "The paper's Tables 1-3 (and the surfacing error) per mission and for the deployment, long format "
    "(docs/statistics.md).",
    (
        Col("scope", STR, "", "mission id, or 'deployment'"),
        Col("table", STR, "", "table1 | table2 | table3 | pair:<a>:<b> (Tables 1-3's statistics for a method pair of "
                              "[report] pairs) | surfacing_error (arrivals) | surfacing_error_<reason> | methods "
                              "(statistic <method>:<name>: realised misses, docs/aiming.md) | "
                              "heading_offset | firmware (heading controller vs c_heading; values in bearing_deg) | "
                              "dr_error (DR error vs the UKF; values in range_m: m, a ratio or a fraction as the "
                              "statistic names)"),
        Col("statistic", STR, "", "median | min | max | mean | std | n | excluded_<reason>; surfacing_error "
                                  "also <stat>_per_km and n_segments"),
        Col("range_m", F64, "m", "statistic of the signed range difference, or of the surfacing error (m; m/km "
                                 "for *_per_km); a count for n / excluded_*; NaN for heading_offset"),
        Col("bearing_deg", F64, "deg", "statistic of the bearing difference wrapped to [-180, 180), or of the "
                                       "heading offset; a count for n / excluded_*; NaN for surfacing_error"),
    ),
)

TRUTH = Table(
    "truth", "truth.parquet",
    "Simulator ground truth, one row per surfacing of a virtual glider (synthetic).",
    (
        Col("glider", STR, "", "glider name"),
        Col("mission", STR, "", "mission id <glider>-<year>-<yday>-<n>"),
        Col("aim_method", STR, "", "glider (on-board aiming) | ocean (aiming with the ocean model)"),
        Col("model_error_mps", F64, "m/s", "RMS per component of truth - model"),
        Col("seed", I64, "", "seed of the sensor and GPS draws"),
        Col("surfacing_id", I32, "", "0-based surfacing index in the mission (0: the start)"),
        Col("because", STR, "", "why it surfaced: start | waypoint (DR reached the aim point) | max_dive_time"),
        Col("arrive_time_utc", UTC, "UTC", "arrival at the surface (mission start for surfacing 0)"),
        Col("true_lat_deg", F64, "deg", "true position on arrival, latitude"),
        Col("true_lon_deg", F64, "deg", "true position on arrival, longitude"),
        Col("dr_lat_deg", F64, "deg", "dead-reckoned position on arrival (the previous aim point unless cut short), latitude; NaN at 0"),
        Col("dr_lon_deg", F64, "deg", "dead-reckoned position on arrival, longitude"),
        Col("fix_time_utc", UTC, "UTC", "time of the GPS fix the dialog prints (L)"),
        Col("fix_lat_deg", F64, "deg", "GPS fix L (noise, DDMM.MMM resolution), latitude"),
        Col("fix_lon_deg", F64, "deg", "GPS fix L, longitude"),
        Col("true_fix_lat_deg", F64, "deg", "true position at the fix time, latitude"),
        Col("true_fix_lon_deg", F64, "deg", "true position at the fix time, longitude"),
        Col("dive_time_utc", UTC, "UTC", "start of the next dive (after the surface drift)"),
        Col("true_dive_lat_deg", F64, "deg", "true position at the dive, latitude"),
        Col("true_dive_lon_deg", F64, "deg", "true position at the dive, longitude"),
        Col("water_vx_mps", F64, "m/s", "published current estimate east (fix - DR) / time underwater; 0 at 0"),
        Col("water_vy_mps", F64, "m/s", "published current estimate north"),
        Col("first_fix_water_vx_mps", F64, "m/s", "2 -> 3 current update at the first fix, east (slocum truth; = water_vx otherwise)"),
        Col("first_fix_water_vy_mps", F64, "m/s", "2 -> 3 current update at the first fix, north"),
        Col("avg_speed_mps", F64, "m/s", "m_avg_speed in force for the next dive (mean DR speed of the dive before)"),
        Col("prev_wpt_lat_deg", F64, "deg", "waypoint the previous dive aimed for, latitude (NaN at 0)"),
        Col("prev_wpt_lon_deg", F64, "deg", "waypoint the previous dive aimed for, longitude"),
        Col("segment_length_m", F64, "m", "|W - L| of the previous dive (NaN at 0)"),
        Col("surfacing_error_m", F64, "m", "|true arrival - W| of the previous dive (NaN at 0)"),
        Col("wpt_lat_deg", F64, "deg", "goal waypoint W of the next dive, latitude"),
        Col("wpt_lon_deg", F64, "deg", "goal waypoint W of the next dive, longitude"),
        Col("aim_glider_lat_deg", F64, "deg", "on-board aim point A_glider from L, latitude"),
        Col("aim_glider_lon_deg", F64, "deg", "on-board aim point A_glider from L, longitude"),
        Col("aim_ocean_lat_deg", F64, "deg", "ocean-model aim point (ocean-aiming gliders; NaN otherwise), latitude"),
        Col("aim_ocean_lon_deg", F64, "deg", "ocean-model aim point, longitude"),
        Col("aim_lat_deg", F64, "deg", "aim point the glider used, latitude"),
        Col("aim_lon_deg", F64, "deg", "aim point the glider used, longitude"),
        Col("heading_deg", F64, "deg", "bearing L -> used aim point, clockwise from north"),
        Col("dive_duration_s", F64, "s", "time underwater of the next dive, |A - L| / U"),
        Col("dr_error_east_m", F64, "m", "dead-reckoning error of the next dive (true end - DR end; drawn by the kinematic truth), east"),
        Col("dr_error_north_m", F64, "m", "dead-reckoning error drawn for the next dive, north"),
        Col("true_speed_mps", F64, "m/s", "mean true horizontal through-water speed of the next dive"),
        Col("heading_residual_rms_deg", F64, "deg", "RMS of measured - commanded heading (m_heading - c_heading) over the next dive (slocum truth; NaN otherwise)"),
        Col("synthetic", BOOL, "", "always true: simulator output"),
    ),
)

TWIN = Table(
    "twin", "twin/summary.csv",
    "Twin experiment: surfacing-error distribution per model-error level and aiming method (synthetic).",
    (
        Col("scenario", STR, "", "scenario name"),
        Col("model_error_mps", F64, "m/s", "RMS per component of truth - model"),
        Col("aim_method", STR, "", "glider (on-board aiming) | ocean (ocean-model aiming)"),
        Col("n_segments", I32, "", "segments scored (all seeds)"),
        Col("n_seeds", I32, "", "seeds flown"),
        Col("measured_error_mps", F64, "m/s", "RMS per component of truth - model measured over the region (pipeline.sim.fields.measured_error_mps)"),
        Col("median_m", F64, "m", "median surfacing error |true arrival - W| (all seeds pooled)"),
        Col("median_ci_low_m", F64, "m", "95 % confidence interval of the median over seeds (t interval of the per-seed medians), low; NaN with one seed"),
        Col("median_ci_high_m", F64, "m", "95 % confidence interval of the median over seeds, high"),
        Col("mean_m", F64, "m", "mean surfacing error"),
        Col("p90_m", F64, "m", "90th percentile of the surfacing error"),
        Col("median_m_per_km", F64, "m/km", "median of surfacing error / segment length |W - L|"),
        Col("mean_m_per_km", F64, "m/km", "mean of surfacing error / segment length"),
        Col("p90_m_per_km", F64, "m/km", "90th percentile of surfacing error / segment length"),
        Col("median_segment_km", F64, "km", "median segment length |W - L|"),
    ),
)

TABLES: tuple[Table, ...] = (SURFACINGS, SEGMENTS, REJECTS, SENSORS, NAVIGATION, STEERING, WAYPOINTS, SETTINGS, REPLAY, TRACKS,
                             AIMS, FORECASTS, REPORT_TABLES, TRUTH, TWIN)


@dataclass(frozen=True)
class Vocab:
    """The community name of a column: OG1 1.0 variable (OceanGliders), IOOS Glider DAC 3.0
    variable, CF units and CF standard name ('' when that convention has none)."""

    og1: str
    ioos: str
    units: str
    standard_name: str = ""


#: "table.column" -> its OG1 / IOOS DAC equivalents (docs/schema.md, pipeline.export.og1)
VOCABULARY: dict[str, Vocab] = {
    "navigation.time_utc": Vocab("TIME", "time", "seconds since 1970-01-01T00:00:00Z", "time"),
    "navigation.lat_deg": Vocab("LATITUDE", "lat", "degrees_north", "latitude"),
    "navigation.lon_deg": Vocab("LONGITUDE", "lon", "degrees_east", "longitude"),
    "navigation.depth_m": Vocab("DEPTH", "depth", "m", "depth"),
    "navigation.heading_deg": Vocab("HEADING", "", "degrees", "platform_orientation"),
    "navigation.pitch_deg": Vocab("PITCH", "", "degrees", "platform_pitch"),
    "navigation.roll_deg": Vocab("ROLL", "", "degrees", "platform_roll"),
    "navigation.wpt_lat_deg": Vocab("WAYPOINT_LATITUDE", "", "degrees_north"),
    "navigation.wpt_lon_deg": Vocab("WAYPOINT_LONGITUDE", "", "degrees_east"),
    "surfacings.time_utc": Vocab("TIME_GPS", "", "seconds since 1970-01-01T00:00:00Z"),
    "surfacings.gps_lat_deg": Vocab("LATITUDE_GPS", "", "degrees_north", "latitude"),
    "surfacings.gps_lon_deg": Vocab("LONGITUDE_GPS", "", "degrees_east", "longitude"),
    "surfacings.last_fix_time_utc": Vocab("TIME_GPS", "", "seconds since 1970-01-01T00:00:00Z"),
    "surfacings.last_fix_lat_deg": Vocab("LATITUDE_GPS", "", "degrees_north", "latitude"),
    "surfacings.last_fix_lon_deg": Vocab("LONGITUDE_GPS", "", "degrees_east", "longitude"),
    "surfacings.wpt_lat_deg": Vocab("WAYPOINT_LATITUDE", "", "degrees_north"),
    "surfacings.wpt_lon_deg": Vocab("WAYPOINT_LONGITUDE", "", "degrees_east"),
    "surfacings.water_vx_mps": Vocab("WATERCURRENTS_U", "u", "m s-1", "eastward_sea_water_velocity"),
    "surfacings.water_vy_mps": Vocab("WATERCURRENTS_V", "v", "m s-1", "northward_sea_water_velocity"),
    "segments.heading_deg": Vocab("HEADING", "", "degrees", "platform_orientation"),
    "segments.max_depth_m": Vocab("", "", "m", "depth"),
    "segments.speed_mps": Vocab("", "", "m s-1", "platform_speed_wrt_sea_water"),
    "tracks.time_utc": Vocab("TIME", "time", "seconds since 1970-01-01T00:00:00Z", "time"),
    "tracks.lat_deg": Vocab("LATITUDE", "lat", "degrees_north", "latitude"),
    "tracks.lon_deg": Vocab("LONGITUDE", "lon", "degrees_east", "longitude"),
    "tracks.depth_m": Vocab("DEPTH", "depth", "m", "depth"),
    "tracks.u_east_mps": Vocab("", "", "m s-1", "eastward_sea_water_velocity"),
    "tracks.v_north_mps": Vocab("", "", "m s-1", "northward_sea_water_velocity"),
}


def empty_frame(table: Table):
    """An empty DataFrame with the table's columns and dtypes (a fresh copy each call)."""
    frame = _EMPTY.get(table.name)
    if frame is None:  # the Arrow -> pandas conversion costs milliseconds, and ingest asks often
        frame = _EMPTY[table.name] = table.schema.empty_table().to_pandas()
    return frame.copy()


_EMPTY: dict = {}


def render_markdown() -> str:
    out = [
        "# Parquet tables",
        "",
        "Generated from `pipeline/schema.py` (`python -m pipeline.schema > docs/schema.md`).",
        "Times are `timestamp[ns, UTC]`; latitudes and longitudes are WGS84 decimal degrees;",
        "bearings are clockwise from true north. Files live under `DIR/<deployment>/`",
        "(`pipeline.layout.DeploymentLayout`): a deployment table `<table>.parquet` holds every mission,",
        "its per-mission partitions `<table>/<mission>.parquet` the same columns (one table per folder).",
        "`source_file` is relative to the archive root recorded in the file's Parquet metadata",
        "(key `glider_replay:archive_root`; `pipeline.io.archive_root(path)` reads it).",
        "",
    ]
    for t in TABLES:
        out += [f"## {t.name} (`{t.path}`)", "", t.doc, "", "| column | type | unit | meaning |", "|---|---|---|---|"]
        out += [f"| `{c.name}` | {c.type} | {c.unit} | {c.doc} |" for c in t.cols]
        out.append("")
    out += ["## Community names (`VOCABULARY`)", "",
            "OG1 1.0 (OceanGliders, `pipeline.export.og1`) and IOOS Glider DAC 3.0 names of the columns that",
            "have one, with the CF units and standard name they are written with.", "",
            "| column | OG1 | IOOS DAC | CF units | CF standard_name |", "|---|---|---|---|---|"]
    out += [f"| `{k}` | {v.og1 and f'`{v.og1}`'} | {v.ioos and f'`{v.ioos}`'} | {v.units} | {v.standard_name} |"
            for k, v in VOCABULARY.items()]
    out.append("")
    return "\n".join(out)


if __name__ == "__main__":
    print(render_markdown(), end="")
