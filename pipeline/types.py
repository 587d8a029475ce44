"""Allowed values of the pipeline's options, as ``Literal`` aliases in one place."""

from typing import Literal, get_args

#: How the on-board aim point is replayed: the Slocum firmware form A = W - v_c |W - L| / U,
#: or the exact constant-current solution of |W - L - v_c T| = U T.
OnboardForm = Literal["firmware", "exact"]

#: Which aiming method of the registry (:mod:`pipeline.aiming`) a virtual glider (simulator)
#: flies: the firmware's (``glider``), the ocean model's (``ocean``), the exact constant-current
#: aim with the current in force (``persistence``), with the causal tidal fit of its own earlier
#: currents (``tidal``) or the fleet's objective analysis (``fleet``), the model plus its recent
#: bias (``hybrid``), or with the true depth-mean current at the dive (``oracle``). All but
#: ``glider`` and ``ocean`` need the truth glider (``flight_model = "slocum"``).
AimMethod = Literal["glider", "ocean", "persistence", "tidal", "fleet", "hybrid", "oracle"]

#: The simulator's truth flight: ``slocum`` (hydrodynamic flight navigated by the firmware,
#: :mod:`pipeline.sim.slocum`) or ``kinematic`` (the replay's own sawtooth and one aim per dive).
SimFlightModel = Literal["slocum", "kinematic"]

#: How the simulator's truth differs from its model: ``added`` (model + a correlated random
#: current), ``lagged`` (the model's circulation at a later time: a different field) or
#: ``smoothed`` (the truth a real ROMS file, ``[ocean] field = "roms"``; the model its spatial
#: low-pass plus a constant bias: :mod:`pipeline.sim.realfield`).
ModelErrorKind = Literal["added", "lagged", "smoothed"]

#: The built-in ocean-model products (shapes a reader understands). More are registered with
#: :func:`pipeline.ocean.product.register`; a source's ``kind`` is checked against
#: :func:`pipeline.ocean.product.names`, which starts with these.
OceanKind = Literal["roms", "depth_level", "cf"]

#: How a gridded ocean product places its currents in depth (pipeline.ocean.vertical):
#: ROMS s-coordinates, fixed depth levels, or none (one current at every depth).
VerticalKind = Literal["sigma", "levels", "none"]

#: Where an ocean source's data lives.
OceanLocation = Literal["file", "glob", "directory", "opendap", "template", "copernicusmarine", "synthetic"]

#: ROMS vertical transform and stretching functions supported.
Vtransform = Literal[1, 2]
Vstretching = Literal[1, 2, 3, 4]

#: Kinds of input file ingest recognises.
SourceKind = Literal["slocum", "dockserver", "mission_ma", "mission_mi", "cache"]

#: Why a sample of an ocean field is NaN (0 = valid). ``outside_depth``: below the deepest level
#: of a fetched subset whose deeper levels were left out (the source has them: fetch deeper).
SampleReason = Literal["ok", "land", "outside_time", "outside_space", "below_bottom", "outside_depth"]
SAMPLE_REASONS: tuple[str, ...] = get_args(SampleReason)

#: Where a surfacing's current in force (``water_v*``) came from (docs/ingest.md).
WaterVSource = Literal["postfix", "logged_in_dive", "first_fix", "carried", "dialog", "none"]
WATER_V_SOURCES: tuple[str, ...] = get_args(WaterVSource)

#: Where a glider's own setting (u_use_current_correction, m_avg_speed) came from. Ingest gives
#: ``binary`` / ``dialog`` / ``previous_segment`` (speed) / ``none``; replay adds ``mission_file``
#: and ``default`` (the configured value) for the current-correction switch.
SettingSource = Literal["binary", "dialog", "previous_segment", "mission_file", "default", "none"]

#: Why a glider surfaced (docs/ingest.md "Why it surfaced").
SurfaceReason = Literal["waypoint", "timer", "yo_count", "science", "mission_end", "abort", "unknown"]
SURFACE_REASONS: tuple[str, ...] = get_args(SurfaceReason)

#: How a segment was told to be a dive or not: ``x_dr_state`` (1 = underwater logged), the
#: deployment-relative ``depth`` criterion, or ``unknown`` (no depth either: kept as a dive).
DiveSource = Literal["x_dr_state", "depth", "unknown"]

#: Which speed the on-board aim (A_glider) divides by: the glider's own (``firmware``: the
#: segment's ``avg_speed_mps``, else ``speed_mps``) or the paper's constant ``speed_mps``.
OnboardSpeed = Literal["firmware", "constant"]

#: The frame the heading controller is replayed in: the firmware's local mission coordinates
#: (``lmc``: m_x_lmc / c_wpt_x_lmc, falling back to geodesic where they are not logged) or plain
#: geodesic bearings from the DR position (``geodesic``; off by the LMC's grid rotation).
SteeringFrame = Literal["lmc", "geodesic"]

#: Where a stage runs (``pipeline.run.registry``): one task per ``mission``, or once per
#: ``deployment`` in the driver; and where an export format writes (one file per ``mission``, or
#: files per glider for the whole ``deployment``).
StageScope = Literal["mission", "deployment"]
