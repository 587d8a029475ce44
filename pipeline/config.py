"""Typed parameters shared by the stages. The catalog (``pipeline.run.catalog``) builds them
from TOML and validates them; the CLI builds them from flags. Defaults are the paper's values."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any, get_args

from pipeline.errors import ConfigError
from pipeline.types import OceanLocation, OnboardForm, OnboardSpeed


#: The paper's flight (Smith et al., "Aiming ..."): horizontal through-water speed 0.75 km/h
#: (m/s), dive and climb pitch (deg) and yo depth (m). Every default that means "the paper's"
#: refers to these (a test scans the package for a second definition).
PAPER_SPEED_KMH = 0.75
PAPER_SPEED_MPS = PAPER_SPEED_KMH / 3.6
PAPER_PITCH_DEG = 26.0
PAPER_MAX_DEPTH_M = 60.0

#: A goal waypoint (or a segment) farther than this from L is a bogus or far-off goal (seen in
#: real data: (0, 0)): fetch keeps it out of the ocean subset's box, the UKF gives such a segment
#: no ellipse. (Replay's ``wpt_out_of_reach`` is another rule: what a dive of ``max_dive_s`` at
#: the segment's speed cannot reach, :meth:`ReplayParams.reach_m`.)
MAX_WAYPOINT_RANGE_M = 50_000.0


def _positive(name: str, value: float, *, allow_zero: bool = False, most: float = 1e12) -> None:
    """``value`` > 0 (``allow_zero``: >= 0) and at most ``most`` (a finite, plausible number)."""
    ok = (value >= 0 if allow_zero else value > 0) and value <= most
    if not ok:
        raise ConfigError(f"{name} must be {'>= 0' if allow_zero else '> 0'} and <= {most:g}, got {value!r}")


def _between(name: str, value: float, lo: float, hi: float, unit: str) -> None:
    if not lo <= value <= hi:
        raise ConfigError(f"{name} must be in [{lo:g}, {hi:g}] {unit}, got {value!r}")


@dataclass(frozen=True)
class UkfNoise:
    """Noise model of the dead-reckoning UKF (paper section "Dead reckoning error estimation").

    Sensor accuracies are the paper's (PNI TCM2, SBE 41CP). The process noise is not given by the
    paper; the defaults reproduce its published ellipses (see ``docs/ukf.md``).
    """

    heading_rms_deg: float = 1.0
    roll_pitch_rms_deg: float = 0.2
    attitude_rate_hz: float = 5.0
    depth_rms_m: float = 2.03
    pressure_rate_hz: float = 1.0
    #: white-noise body acceleration spectral density, body x (forward), y (starboard), z (down)
    q_v_mps2_per_s: tuple[float, float, float] = (0.56 * 1.28e-7, 1.28e-7, 1.28e-7)
    #: white-noise angular-rate spectral density (rad^2/s), all axes
    q_q_rad2_per_s: float = 1e-6
    #: initial body-velocity variance ((m/s)^2)
    v0_var_mps2: float = 1e-10

    def __post_init__(self) -> None:
        for k, most in (("heading_rms_deg", 180.0), ("roll_pitch_rms_deg", 90.0), ("depth_rms_m", 1000.0),
                        ("q_q_rad2_per_s", 1.0)):
            _positive(f"ukf.{k}", getattr(self, k), most=most)
        for k in ("attitude_rate_hz", "pressure_rate_hz"):  # the filter steps at these rates
            _between(f"ukf.{k}", getattr(self, k), 1e-3, 100.0, "Hz")
        _positive("ukf.v0_var_mps2", self.v0_var_mps2, allow_zero=True, most=1.0)
        if len(self.q_v_mps2_per_s) != 3:
            raise ConfigError(f"ukf.q_v_mps2_per_s needs 3 values (body x, y, z), got {self.q_v_mps2_per_s!r}")
        for q in self.q_v_mps2_per_s:
            _positive("ukf.q_v_mps2_per_s", q, allow_zero=True, most=1.0)


@dataclass(frozen=True)
class ReplayParams:
    """Flight model and aiming options of the replay (issue: replay)."""

    speed_mps: float = PAPER_SPEED_MPS
    pitch_deg: float = PAPER_PITCH_DEG
    default_max_depth_m: float = PAPER_MAX_DEPTH_M
    #: use the segment's measured max depth when the data has one
    use_measured_depth: bool = True
    #: use the segment's measured pitch / speed when the data has them
    use_measured_pitch: bool = False
    use_measured_speed: bool = False
    onboard_form: OnboardForm = "firmware"
    #: the speed A_glider divides by: the glider's own (``firmware``: the segment's
    #: avg_speed_mps, m_avg_speed where logged; ``speed_mps`` where unknown) or ``constant``
    #: (the paper's ``speed_mps`` for every segment)
    onboard_speed: OnboardSpeed = "firmware"
    #: None: the u_use_current_correction the glider logged, else the mission files', else on
    current_correction: bool | None = None
    #: end segments on whole yos, as a glider does (off in the paper's computation)
    whole_yos: bool = False
    tolerance_m: float = 1.0
    #: flights per segment at most, for the aims through a field (pipeline.glider.solver)
    max_iterations: int = 30
    #: the longest dive a glider may take (s): an aim needing a longer flight is no aim
    #: (flag aim_beyond_max_dive), a waypoint farther than this at speed_mps is out of reach
    max_dive_s: float = 86400.0
    #: integration step of the flight model (s)
    time_step_s: float = 20.0
    ukf: UkfNoise = field(default_factory=UkfNoise)

    def __post_init__(self) -> None:
        _positive("replay.speed_mps", self.speed_mps, most=5.0)
        if not 0.0 < self.pitch_deg < 90.0:
            raise ConfigError(f"replay.pitch_deg must be in (0, 90) degrees, got {self.pitch_deg!r}")
        _positive("replay.default_max_depth_m", self.default_max_depth_m, most=11_000.0)
        _positive("replay.tolerance_m", self.tolerance_m, most=100_000.0)
        # a flight of days at a step under 0.1 s would not fit in memory; over 10 min misses the yos
        _between("replay.time_step_s", self.time_step_s, 0.1, 600.0, "s")
        if not 1 <= self.max_iterations <= 1000:
            raise ConfigError(f"replay.max_iterations must be in [1, 1000], got {self.max_iterations!r}")
        _between("replay.max_dive_s", self.max_dive_s, 60.0, 30 * 86400.0, "s")
        for name, allowed in (("onboard_form", OnboardForm), ("onboard_speed", OnboardSpeed)):
            if getattr(self, name) not in get_args(allowed):
                raise ConfigError(f"replay.{name} must be one of {', '.join(map(repr, get_args(allowed)))}, "
                                  f"got {getattr(self, name)!r}")

    def reach_m(self, speed_mps):
        """The farthest a waypoint may lie from L (m) for a dive of at most ``max_dive_s`` at
        ``speed_mps`` (m/s, scalar or array): beyond it the waypoint is out of reach."""
        return self.max_dive_s * speed_mps

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class ReportParams:
    """What the report adds to the paper's tables (catalog ``[report]``).

    ``pairs``: pairs (a, b) of registered aiming methods (``pipeline.aiming``); ``tables.csv``
    holds, for each, the statistics Tables 1-3 hold, of L to A_a against L to A_b (table
    ``pair:<a>:<b>``, ``docs/statistics.md``).
    """

    pairs: tuple[tuple[str, str], ...] = ()

    def __post_init__(self) -> None:
        if not self.pairs:
            return
        from pipeline.aiming import methods  # the registry imports this module

        names = [m.name for m in methods()]
        for i, pair in enumerate(self.pairs):
            if len(pair) != 2 or pair[0] == pair[1]:
                raise ConfigError(f"report.pairs[{i}]: expected two different method names, got {list(pair)!r}")
            for name in pair:
                if name not in names:
                    raise ConfigError(f"report.pairs[{i}]: {name!r} is no registered aiming method; use one of "
                                      f"{', '.join(names)} (or register it in pipeline.aiming)")

    def to_dict(self) -> dict[str, Any]:
        return {"pairs": [list(p) for p in self.pairs]}


#: keys of a synthetic source's options (``[ocean.synthetic]``): the field (pipeline.ocean.zoo
#: ``from_options``), how far the generated box and times reach beyond the mission's, and the
#: ROMS generator's grid options (pipeline.ocean.generator ``write_roms``)
SYNTHETIC_KEYS = ("field", "params", "seed", "margin_deg", "time_pad_h", "resolution_m", "n_levels", "vtransform",
                  "vstretching", "angle_deg", "angle_spread_deg")


@dataclass(frozen=True)
class OceanSourceSpec:
    """Where an ocean model's currents come from (catalog ``[ocean]`` tables).

    ``location`` says how ``path`` is read: a local ``file``, a ``glob`` or ``directory`` of files,
    an ``opendap`` URL, a URL/path ``template`` with ``{time:...}`` in it (one file per
    ``template_step_h`` hours), or ``synthetic``: a field of the project's ROMS generator
    (``synthetic`` options) written into the cache on first use.
    """

    name: str
    location: OceanLocation
    path: str = ""
    #: the ocean product (a name of pipeline.ocean.product.names(): the built-in OceanKind or a
    #: registered one; the catalog and the CLI check it)
    kind: str = "roms"
    template_step_h: float = 1.0
    margin_deg: float = 0.05
    synthetic: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        extra = sorted(set(self.synthetic) - set(SYNTHETIC_KEYS))
        if extra:
            raise ConfigError(f"ocean.synthetic: unknown key(s) {', '.join(extra)}; allowed: {', '.join(SYNTHETIC_KEYS)}")
        _positive("ocean.template_step_h", self.template_step_h, most=24.0 * 366)
        _positive("ocean.margin_deg", self.margin_deg, allow_zero=True, most=10.0)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)
