"""Dead-reckoning UKF (issue 5): the fast numba filter against the filterpy reference on the same
model in the same run, and the per-segment ellipses of a replay.

* Full 2000 m case (60 m yos, 26 deg, 0.75 km/h, attitude 5 Hz + pressure 1 Hz: 48,000 steps,
  9,600 pressure updates) with the fast filter; filterpy runs the first ``REF_STEPS`` steps and
  is compared per step. Targets: >= 200x filterpy's per-step speed, < 1 s for the full case.
* 293 segments like modena-20160909T1758's (121 distinct depths 3-22 m, lengths 0.1-7 km) through
  ``segment_ellipses`` (depth nodes), against the replaced path (one exact filter run per
  distinct depth, 8.4 M steps: 30-120 s on the 2 shared cores) in the same run, with the
  interpolation error. Target: < 15 s.
"""

from __future__ import annotations

import os
import time

import numpy as np

REF_STEPS = 1500
FULL_DISTANCE_M = 2000.0
#: modena-20160909T1758's segments come in 3 missions of 120, 67 and 106
MISSION_SPLITS = [120, 187]


def _best_of(fn, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    from pipeline.config import UkfNoise
    import pipeline.replay.ukf as ukf
    from pipeline.config import PAPER_MAX_DEPTH_M, PAPER_PITCH_DEG, PAPER_SPEED_MPS
    from pipeline.replay.ukf import DEPTH_NODE_RATIO, fast, model, segment_ellipses
    from pipeline.testing import ukf_reference as reference

    print(f"load average before the run: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores "
          "(other processes share the cores: the times scale with it)")
    su = model.setup(UkfNoise(), max_depth_m=PAPER_MAX_DEPTH_M, pitch_deg=PAPER_PITCH_DEG, speed_mps=PAPER_SPEED_MPS)
    n_full = int(round(FULL_DISTANCE_M / PAPER_SPEED_MPS / su.dt_s))
    t0 = time.perf_counter()
    fast.run(su, np.array([10]))  # compile (or load numba's cache)
    compile_s = time.perf_counter() - t0

    fast_s = _best_of(lambda: fast.run(su, np.array([n_full])), 3)
    t0 = time.perf_counter()
    p_ref = reference.run(su, REF_STEPS)
    ref_s = time.perf_counter() - t0
    p_fast = fast.run(su, np.array([REF_STEPS]))[0]
    diff = np.max(np.abs(p_fast - p_ref) / np.sqrt(np.outer(np.diag(p_ref), np.diag(p_ref))))

    fast_step_us = fast_s / n_full * 1e6
    ref_step_us = ref_s / REF_STEPS * 1e6
    print(f"full 2000 m case: {n_full} attitude steps, {n_full // su.pressure_every} pressure updates")
    print(f"  fast (numba):        {fast_s:8.3f} s  = {fast_step_us:8.2f} us/step   (target < 1 s; "
          f"first call incl. compile/cache load {compile_s:.2f} s)")
    print(f"  filterpy reference:  {ref_s:8.3f} s for {REF_STEPS} steps = {ref_step_us:8.1f} us/step "
          f"(full case extrapolated: {ref_step_us * n_full / 1e6:.0f} s)")
    print(f"  speed-up per step:   {ref_step_us / fast_step_us:8.0f}x  (target >= 200x)")
    print(f"  covariance after {REF_STEPS} steps, max |fast - filterpy| / sqrt(Pii Pjj) = {diff:.1e} (target 1e-6)")

    lengths, depths = _modena_like(np.random.default_rng(5))
    segment_ellipses(lengths[:2], depths[:2], pitch_deg=PAPER_PITCH_DEG, speed_mps=PAPER_SPEED_MPS)  # compile
    ukf.clear_node_cache()  # no node kept from an earlier call
    t0 = time.perf_counter()
    e = segment_ellipses(lengths, depths, pitch_deg=PAPER_PITCH_DEG, speed_mps=PAPER_SPEED_MPS)
    seg_s = time.perf_counter() - t0
    ukf.clear_node_cache()
    t0 = time.perf_counter()
    for part_l, part_d in zip(np.split(lengths, MISSION_SPLITS), np.split(depths, MISSION_SPLITS)):
        segment_ellipses(part_l, part_d, pitch_deg=PAPER_PITCH_DEG, speed_mps=PAPER_SPEED_MPS)
    missions_s = time.perf_counter() - t0
    lo = np.floor(np.log(depths) / np.log(DEPTH_NODE_RATIO))  # each segment reads nodes lo and lo + 1
    nodes = np.unique(np.concatenate([lo, lo + 1]))
    node_steps = sum((lengths * DEPTH_NODE_RATIO**k / depths)[(lo == k) | (lo + 1 == k)].max()
                     for k in nodes) / PAPER_SPEED_MPS / su.dt_s
    # baseline (the replaced path): one exact run per distinct depth to its longest segment
    t0 = time.perf_counter()
    exact = _exact(su, lengths, depths)
    base_s = time.perf_counter() - t0
    groups = np.unique(depths)
    steps = sum(lengths[depths == d].max() for d in groups) / PAPER_SPEED_MPS / su.dt_s
    print(f"  (load average now {os.getloadavg()[0]:.1f})")
    print(f"{lengths.size} modena-like segment ellipses (lengths {lengths.min():.0f}-{lengths.max():.0f} m, "
          f"{groups.size} distinct depths {depths.min():.1f}-{depths.max():.1f} m):")
    print(f"  depth nodes (ratio {DEPTH_NODE_RATIO}): {seg_s:6.1f} s  ({nodes.size} nodes, "
          f"{node_steps / 1e6:.1f} M filter steps; target < 15 s)")
    print(f"  the same in {len(MISSION_SPLITS) + 1} calls, one per mission as the replay does (nodes kept "
          f"across calls): {missions_s:6.1f} s")
    print(f"  baseline, one exact run per depth: {base_s:6.1f} s  ({groups.size} runs, {steps / 1e6:.1f} M filter steps; "
          f"through filterpy ~{steps * ref_step_us / 1e6 / 3600:.0f} h)  speed-up {base_s / seg_s:.1f}x")
    for k in ("semi_major_m", "semi_minor_m", "vertical_m"):
        rel = np.abs(e[k] / exact[k] - 1.0)
        print(f"  {k:12s} {np.nanmin(e[k]):7.1f}-{np.nanmax(e[k]):7.1f} m, |nodes / exact - 1|: "
              f"max {rel.max():.1e}, median {np.median(rel):.1e}")


def _modena_like(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Segments like those modena-20160909T1758's replay passes (293 segments in 3 missions,
    127 distinct yo depths on the 0.1 m grid, 3-22.4 m with median 16.2 m, lengths 93-6903 m
    with median 1.5 km; 7.5 M steps for one exact run per depth): depths 22.5 m less a gamma
    deviate, lengths log-normal, drawn with the same spread."""
    n = 293
    depths = np.round(np.clip(22.5 - rng.gamma(2.0, 3.5, n), 3.0, 22.5), 1)
    lengths = np.clip(rng.lognormal(np.log(1500.0), 0.75, n), 90.0, 7000.0)
    return lengths, depths


def _exact(su, lengths: np.ndarray, depths: np.ndarray) -> dict[str, np.ndarray]:
    """The replaced path: one filter run per distinct depth to its longest segment, read at
    every segment's step (exact; ``su``: the FilterSetup of the pitch and speed flown)."""
    from pipeline.replay.ukf import _summaries, fast

    groups, member = np.unique(depths, return_inverse=True)
    steps = np.rint(lengths / su.speed_mps / su.dt_s).astype(np.int64)
    covs = fast.run_groups(su, groups, np.full(groups.size, su.pitch_rad), np.full(groups.size, su.speed_mps),
                           [steps[member == g] for g in range(groups.size)])
    cov = np.empty((lengths.size, 9, 9))
    for g, c in enumerate(covs):
        cov[member == g] = c
    return _summaries(cov)


if __name__ == "__main__":
    main()
