"""The record of a mission's fetch, ``DIR/<dep>/ocean/<mission>.json``: what was fetched, from
where, its coverage, the SHA-256 of the cached subset and the per-segment coverage status; read
back to tell whether a fetch is up to date and to open the subset (:func:`open_fetched`)."""

from __future__ import annotations

from pathlib import Path

from pipeline import io
from pipeline.errors import (ConfigError, CorruptFileError, NotCoveredError, OutsideSpatialCoverageError, OutsideTemporalCoverageError,
                             PipelineError)
from pipeline.layout import DeploymentLayout
from pipeline.ocean import cache
from pipeline.ocean.open import open_reader
from pipeline.ocean.product import SubsettableReader


def up_to_date(record_path: Path, request: str) -> dict | None:
    """The record at ``record_path`` when it was made for ``request`` and its subset is intact
    (:func:`pipeline.ocean.cache.verified`), else None."""
    if not record_path.exists():
        return None
    old = io.read_json(record_path)
    cached = old.get("cache_file")
    intact = cached is None or cache.verified(Path(cached)) == old.get("sha256")
    return old if old.get("request_key") == request and intact else None


def describe(record: dict, path: Path, kind: str) -> None:
    """Add to ``record`` what the subset at ``path`` holds (opened as product ``kind``): its file
    and SHA-256, variables, product, coverage, levels cut and what its reader assumed."""
    reader = open_reader(path, kind)
    try:
        cov = reader.coverage()
        record.update(cache_file=str(path.resolve()), sha256=io.read_json(cache.sidecar(path))["sha256"],
                      variables=list(reader.meta.variables), kind=reader.meta.kind,
                      synthetic=record["synthetic"] or reader.synthetic,
                      time_coverage=[str(cov.time_start), str(cov.time_end)],
                      box={"lat_min_deg": cov.lat_min_deg, "lat_max_deg": cov.lat_max_deg,
                           "lon_min_deg": cov.lon_min_deg, "lon_max_deg": cov.lon_max_deg,
                           "max_depth_m": cov.max_depth_m},
                      levels_cut=reader.meta.levels_cut, assumed=reader.attrs.get("assumed", {}))
    finally:
        reader.close()


def open_fetched(deployment_dir: Path, mission: str) -> SubsettableReader:
    """A reader over the subset :func:`pipeline.ocean.stage.fetch` cached for ``mission``."""
    record_path = DeploymentLayout(deployment_dir).ocean_record(mission)
    if not record_path.exists():
        raise ConfigError(f"{record_path} not found: run `fetch` for this deployment first")
    rec = io.read_json(record_path)
    if not rec.get("cache_file"):
        if not rec["segments"]:
            raise NotCoveredError(f"mission {mission} has no segments: nothing was fetched (see {record_path})")
        errors = {s["error"] for s in rec["segments"]}
        cls = OutsideTemporalCoverageError if OutsideTemporalCoverageError.__name__ in errors else (
            OutsideSpatialCoverageError if errors else NotCoveredError)
        raise cls(f"mission {mission}: ocean source {rec['source']['name']!r} covers none of its segments "
                  f"(see {record_path}); use a source that covers them")
    path = Path(rec["cache_file"])
    if not path.exists():
        raise ConfigError(f"{record_path}: cached subset {path} is missing; re-run `fetch`")
    if rec.get("sha256") and io.sha256_file(path) != rec["sha256"]:
        raise CorruptFileError(f"cached subset {path} differs from the SHA-256 recorded in {record_path} (corrupt or "
                               "replaced): re-run `fetch` (it fetches it again), or delete both files")
    try:
        reader = open_reader(path, rec.get("kind"))
    except PipelineError:
        raise
    except Exception as exc:
        raise CorruptFileError(f"cached subset {path} cannot be read ({type(exc).__name__}: {exc}): delete it and "
                               f"{record_path}, then re-run `fetch`") from exc
    reader.name = rec["source"]["name"]
    reader.synthetic = bool(rec.get("synthetic")) or reader.synthetic
    reader.attrs.update(fetched_from=rec["paths"], sha256=rec.get("sha256"), record=str(record_path))
    return reader
