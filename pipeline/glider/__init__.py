"""What a Slocum glider computes on board, with no I/O: the heading controller
(:mod:`pipeline.glider.steering`). Replay and simulator both import it."""
