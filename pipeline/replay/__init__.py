"""Replay of the aiming: flight model, on-board and ocean-model aiming, the replay stage."""

from pipeline.replay.stage import replay

__all__ = ["replay"]
