"""The synthetic ingested deployments of the replay tests."""

from tests.replay.conftest import factories  # noqa: F401 (a fixture)
