"""The run log of a deployment (``pipeline.log.run_log``) while another deployment runs in
another thread of the same driver."""

from __future__ import annotations

import logging
import threading

from pipeline.log import run_log


def test_two_threads_run_logs_keep_their_own_records_and_share_the_others(tmp_path):
    log = logging.getLogger("pipeline.test_log")
    opened, done = threading.Barrier(3), threading.Event()

    def deployment(name: str) -> None:
        with run_log(tmp_path / name / "run.log"):
            opened.wait()
            log.info("record of deployment %s", name)
            done.wait()

    threads = [threading.Thread(target=deployment, args=(n,)) for n in ("a", "b")]
    for t in threads:
        t.start()
    opened.wait()
    log.info("record of a thread without a run log")  # this one: dask's client, say
    done.set()
    for t in threads:
        t.join()
    a, b = ((tmp_path / n / "run.log").read_text() for n in ("a", "b"))
    assert "deployment a" in a and "deployment b" not in a
    assert "deployment b" in b and "deployment a" not in b
    assert "without a run log" in a and "without a run log" in b
    root = logging.getLogger()
    assert not any(isinstance(h, logging.FileHandler) and "run.log" in h.baseFilename for h in root.handlers)
