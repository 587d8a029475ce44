"""Allowed values of the pipeline's options, as ``Literal`` aliases in one place."""

from typing import Literal, get_args

#: How the on-board aim point is replayed: the Slocum firmware form A = W - v_c |W - L| / U,
#: or the exact constant-current solution of |W - L - v_c T| = U T.
OnboardForm = Literal["firmware", "exact"]

#: Which aiming algorithm a virtual glider (simulator) or a replay column uses.
AimMethod = Literal["glider", "ocean"]

#: Shapes of ocean-model products a reader understands.
OceanKind = Literal["roms", "depth_level", "cf"]

#: Where an ocean source's data lives.
OceanLocation = Literal["file", "glob", "directory", "opendap", "template", "synthetic"]

#: ROMS vertical transform and stretching functions supported.
Vtransform = Literal[1, 2]
Vstretching = Literal[1, 2, 3, 4]

#: Kinds of input file ingest recognises.
SourceKind = Literal["slocum", "dockserver", "mission_ma", "mission_mi", "cache"]

#: Why a sample of an ocean field is NaN (0 = valid). ``outside_depth``: below the deepest level
#: of a fetched subset whose deeper levels were left out (the source has them: fetch deeper).
SampleReason = Literal["ok", "land", "outside_time", "outside_space", "below_bottom", "outside_depth"]
SAMPLE_REASONS: tuple[str, ...] = get_args(SampleReason)
