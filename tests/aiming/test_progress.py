"""Progress inside a mission: the aim through a field goes in batches of segments, each a step of
the progress shown; from a dask worker the lines travel to the driver as events."""

from __future__ import annotations

import logging
import time

import numpy as np

from pipeline import log as plog
from pipeline.aiming import base
from pipeline.io import read_table
from pipeline.ocean.zoo import UniformCurrent
from pipeline.replay import replay


def test_the_aim_through_a_field_reports_its_segment_batches(tmp_path, factories, monkeypatch, caplog):
    make_segments, write_deployment = factories
    monkeypatch.setattr(plog, "PROGRESS_EVERY_S", 0.0)
    monkeypatch.setattr(base, "AIM_BATCH", 2)
    dep = write_deployment(tmp_path / "p", {"g-2016-253-0": make_segments(5)})
    with caplog.at_level(logging.INFO, logger=plog.CONSOLE):
        replay(dep, ocean=UniformCurrent(u_east_mps=0.1, v_north_mps=0.0))
    lines = [r.getMessage() for r in caplog.records if r.name == plog.CONSOLE]
    assert any(line.startswith("g-2016-253-0 aim ocean: 1/3 batches done") for line in lines), lines
    assert any(line.startswith("g-2016-253-0 aim hybrid: 2/3 batches done") for line in lines), lines
    aims = read_table(dep / "aims" / "g-2016-253-0.parquet")
    assert (aims.loc[aims["method"] == "ocean", "status"] == "ok").all()  # batching lost no segment


def _work(n: int) -> int:
    plog.PROGRESS_EVERY_S = 0.0  # this worker runs in the test's process (threads)
    return sum(1 for _ in plog.progress(range(n), desc="m aim ocean", total=n, unit="batches"))


def test_progress_in_a_dask_worker_reaches_the_driver():
    from distributed import Client

    got: list[str] = []
    saved = plog.PROGRESS_EVERY_S
    try:
        with Client(processes=False, n_workers=1, threads_per_worker=1, dashboard_address=None) as client:
            client.subscribe_topic(plog.PROGRESS_TOPIC, lambda event: got.append(event[1]))
            assert client.submit(_work, 3).result() == 3
            deadline = time.monotonic() + 10
            while len(got) < 2 and time.monotonic() < deadline:
                time.sleep(0.05)
    finally:
        plog.PROGRESS_EVERY_S = saved
    assert [g.split(" (")[0] for g in got] == ["m aim ocean: 1/3 batches done", "m aim ocean: 2/3 batches done"]
    assert np.all([g.endswith(" s)") for g in got])
