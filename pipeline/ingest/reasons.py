"""Why a glider surfaced: from the surface dialog's ``Because:`` line, or from what the
binaries log. The evidence for each rule is in ``docs/ingest.md`` ("Why it surfaced").

The surface behaviour's ``start_when`` (Slocum ``beh_args.h``, printed in the dialog as
``[behavior surface_N start_when = K]``) says what triggered it:

====  ==========================  =================
K     BAW_...                     surface_reason
====  ==========================  =================
1     STK_IDLE (nothing left)      mission_end
2, 4  PITCH_IDLE / UPDWN_IDLE      yo_count (the yo behaviour finished its half cycles)
6, 9, 10, 12  WHEN_SECS / EVERY_SECS / NOCOMM_SECS   timer
7, 8  WHEN_WPT_DIST / WHEN_HIT_WAYPOINT   waypoint
11    SCI_SURFACE                  science
====  ==========================  =================

The text decides first (``abort``, ``mission done``/``complete``, ``waypoint``) since aborts and
mission ends print no behaviour.
"""

from __future__ import annotations

import re

import numpy as np

from pipeline.types import SurfaceReason

_START_WHEN = re.compile(r"start_when\s*=\s*(\d+)")
_BY_START_WHEN: dict[int, SurfaceReason] = {
    1: "mission_end", 2: "yo_count", 4: "yo_count", 6: "timer", 7: "waypoint", 8: "waypoint",
    9: "timer", 10: "timer", 11: "science", 12: "timer",
}
_BY_TEXT: tuple[tuple[str, SurfaceReason], ...] = (
    ("abort", "abort"), ("mission done", "mission_end"), ("mission complete", "mission_end"),
    ("waypoint", "waypoint"), ("timeout", "timer"), ("timer", "timer"), ("every", "timer"),
    ("no comms", "timer"), ("yo", "yo_count"), ("science", "science"),
)


def reason_from_because(text: str) -> SurfaceReason:
    """``surface_reason`` of a dialog's ``Because:`` text (with its ``[behavior ...]`` part)."""
    low = text.lower()
    for word, reason in _BY_TEXT[:3]:
        if word in low:
            return reason
    m = _START_WHEN.search(low)
    if m and int(m[1]) in _BY_START_WHEN:
        return _BY_START_WHEN[int(m[1])]
    for word, reason in _BY_TEXT[3:]:
        if re.search(rf"\b{word}", low):
            return reason
    return "unknown"


def binary_reasons(n: int, hit_t: np.ndarray, hit_v: np.ndarray, seg_start: np.ndarray, seg_end: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """``surface_reason`` and its source for the ``n`` surfacings of a mission, from
    ``x_hit_a_waypoint`` (set by the goto behaviour when it reaches a waypoint) during the dives
    ``[seg_start, seg_end]`` (s) that end at surfacings 1..n-1. The last surfacing of a mission
    is ``mission_end``; the rest (and the first) ``unknown``.

    A goal waypoint that changes between dives is no evidence of an arrival: on the sbd-only
    shared deployments such surfacings lie a median 2.4-3.7 km from W, farther than W was from L.
    """
    reason = np.full(n, "unknown", dtype=object)
    source = np.full(n, "none", dtype=object)
    if n > 1:
        reason[-1], source[-1] = "mission_end", "last_surfacing"
    if n > 1 and len(hit_t):
        ones = hit_t[hit_v == 1]
        hit = np.searchsorted(ones, seg_end, side="right") > np.searchsorted(ones, seg_start, side="left")
        reason[1:][hit], source[1:][hit] = "waypoint", "x_hit_a_waypoint"
    return reason, source


__all__ = ["binary_reasons", "reason_from_because"]
