"""Benchmarks (`make bench`): each module measures ours against the baseline its issue names,
in the same run, and prints the figures."""
