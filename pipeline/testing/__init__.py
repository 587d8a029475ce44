"""Fixtures and references for the tests and ``bench/``, kept out of the stages: nothing the
pipeline runs imports them.

* :mod:`pipeline.testing.export_sample`: a realistic synthetic replay output (REPLAY + TRACKS +
  SURFACINGS) to exercise the export without ingest and replay.
* :mod:`pipeline.testing.ukf_reference`: the dead-reckoning UKF on filterpy, the reference the
  fast numba filter is held to.

They stay in the package (not under ``tests/``) because ``bench/`` imports them from an
installed checkout.
"""
