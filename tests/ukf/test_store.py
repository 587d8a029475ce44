"""The UKF depth nodes on disk (pipeline.replay.ukf.store): the numbers read back are those of a
run in memory, nodes are resumed from their stored state, and a damaged file is run again."""

from __future__ import annotations

import logging

import numpy as np
import pytest

import pipeline.replay.ukf as ukf
from pipeline.replay.ukf import fast, node_store, segment_ellipses

SPEED = 0.75 / 3.6
KW = dict(pitch_deg=26.0, speed_mps=SPEED)


@pytest.fixture()
def counted(monkeypatch):
    """The filter steps run, counted."""
    steps = [0]
    run = fast.run_series

    def counting(su, depth, pitch, speed, need, start=None):
        steps[0] += int(np.sum(np.asarray(need) - (0 if start is None else start[:, 0])))
        return run(su, depth, pitch, speed, need, start)

    monkeypatch.setattr(fast, "run_series", counting)
    ukf.clear_node_cache()
    yield steps
    ukf.clear_node_cache()


def test_stored_nodes_give_the_numbers_of_a_run_in_memory(tmp_path, counted):
    lengths, depths = [800.0, 2500.0, 1200.0], [33.3, 33.3, 71.0]
    memory = segment_ellipses(lengths, depths, **KW)
    run_in_memory = counted[0]
    ukf.clear_node_cache()
    with node_store(tmp_path):
        short = segment_ellipses([800.0], 33.3, **KW)        # runs and stores two nodes
        ukf.clear_node_cache()                                # a new process: only the disk
        longer = segment_ellipses(lengths, depths, **KW)      # resumes them, runs two more
        ukf.clear_node_cache()
        before = counted[0]
        again = segment_ellipses(lengths, depths, **KW)       # all from disk
    assert counted[0] == before, "a stored node was run again"
    assert before - run_in_memory == run_in_memory, "resuming from the stored states took other steps than one run"
    assert len(list(tmp_path.rglob("*.npz"))) == 4
    for k, v in memory.items():
        np.testing.assert_array_equal(longer[k], v)
        np.testing.assert_array_equal(again[k], v)
        assert short[k][0] == v[0]


@pytest.mark.parametrize("damage", ["truncate", "flip_byte", "zip_flags", "other_key"])
def test_a_damaged_node_file_is_named_removed_and_run_again(tmp_path, counted, caplog, damage):
    with node_store(tmp_path):
        first = segment_ellipses([900.0], 1.1 ** 37, **KW)  # a depth on a node: one file
    (path,) = tmp_path.rglob("*.npz")
    data = path.read_bytes()
    if damage == "truncate":
        path.write_bytes(data[: len(data) // 2])
    elif damage == "flip_byte":  # inside the series' data: the member's CRC-32 no longer matches
        i = len(data) // 2
        path.write_bytes(data[:i] + bytes([data[i] ^ 0xFF]) + data[i + 1:])
    elif damage == "zip_flags":  # the central directory says "encrypted": zipfile raises RuntimeError
        i = data.index(b"PK\x01\x02") + 8
        path.write_bytes(data[:i] + bytes([data[i] | 0x01]) + data[i + 1:])
    else:  # another node's file under this node's name
        with node_store(tmp_path):
            segment_ellipses([900.0], 1.1 ** 40, **KW)
        other = next(p for p in tmp_path.rglob("*.npz") if p != path)
        path.write_bytes(other.read_bytes())
    ukf.clear_node_cache()
    before = counted[0]
    with caplog.at_level(logging.WARNING), node_store(tmp_path):
        again = segment_ellipses([900.0], 1.1 ** 37, **KW)
    assert counted[0] > before, "the damaged node was not run again"
    assert str(path) in caplog.text and "run again" in caplog.text
    for k, v in first.items():
        np.testing.assert_array_equal(again[k], v)
    ukf.clear_node_cache()
    before = counted[0]
    with node_store(tmp_path):  # written again, whole: read back without a run
        segment_ellipses([900.0], 1.1 ** 37, **KW)
    assert counted[0] == before


def test_other_code_versions_are_removed_and_a_node_is_not_replaced_by_a_shorter_one(tmp_path, counted):
    from pipeline.replay.ukf import store

    old = tmp_path / "0123456789abcdef-numba0.0"
    old.mkdir()
    (old / "x.npz").write_bytes(b"an older filter's node")
    store._folder.cache_clear()
    with node_store(tmp_path):
        segment_ellipses([2000.0], 1.1 ** 37, **KW)
    assert not old.exists() and len(list(tmp_path.rglob("*.npz"))) == 1
    series = np.arange(4000.0).reshape(1000, 4)
    state = np.zeros(fast.STATE_SIZE)
    state[0] = 999
    store.save(tmp_path, ("a node",), series, state)
    shorter = state.copy()
    shorter[0] = 99
    store.save(tmp_path, ("a node",), series[:100], shorter)  # another worker ran it less far
    got, got_state = store.load(tmp_path, ("a node",), fast.STATE_SIZE)
    np.testing.assert_array_equal(got, series)
    assert got_state[0] == 999
