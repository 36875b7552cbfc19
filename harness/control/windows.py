"""Travelling activation windows (paper eq. 5, with the missing `- 1`; docs/MODEL.md, "Windows").

Body coordinate s runs from 0 at the head to 1 at the tail (per plane). A window with left edge
s_l and right edge s_r = s_l + L weighs joint s with the two-sigmoid bump

    w(s) = 1/(1 + exp(m (s_l - s))) + 1/(1 + exp(m (s - s_r))) - 1
         = sigmoid(m (s - s_l)) - sigmoid(m (s - s_r)).

Windows tile the body edge to edge, so the weights telescope and sum to ~1 on [0, 1]. They
move tailward at the wave speed v = omega / eta [s-units/s]. Window `id` (0, 1, 2, ... in order
of birth) has its left edge at

    s_l(id, t) = v t + (c - id) L,

with c chosen so that id 0 is the tailmost window alive at t = 0. Edges sit on the sine's zero
crossings when L = pi / eta (phase 0). A window is alive while it overlaps the body by more than
its sigmoid tail, `margin = 5 / m` (weight < 0.7 %): born when s_r > -margin with A_d = A0,
dropped when s_l > 1 + margin. Static windows (no travel) are the n0 tiles of [0, 1], with the
outer edges of the end tiles at -inf and +inf so the head and tail joints get full weight.

This module holds the windows' geometry (counts, margins, edges); the weights themselves are
computed by the law (`law.shape`).
"""

from __future__ import annotations

import math

import numpy as np

EDGE_MARGIN_SLOPES = 5.0
"""Windows live while they overlap the body by more than EDGE_MARGIN_SLOPES / m."""


def initial_window_count(length: float) -> int:
    """Windows on the body at t = 0: edges k L (k >= 0) that start inside [0, 1)."""
    return max(1, int(math.floor((1.0 - 1e-9) / length)) + 1)


def slot_count(length: float, slope: float, travel: bool) -> int:
    """Upper bound on the windows alive at once (fixed-size arrays for state and logs)."""
    if not travel:
        return initial_window_count(length)
    # live left edges lie in (-L - margin, 1 + margin]: at most floor(span / L) + 1 of them
    return int(math.floor((1.0 + length + 2 * margin(slope)) / length + 1e-9)) + 1


def margin(slope: float) -> float:
    """Sigmoid tail beyond which a window no longer counts as on the body [s-units]."""
    return EDGE_MARGIN_SLOPES / slope


def tail_index(length: float, slope: float) -> int:
    """c: the id whose left edge is at 0 at t = 0 when id 0 is the tailmost window alive then."""
    return int(math.floor((1.0 + margin(slope)) / length + 1e-9))


def left_edges(ids: np.ndarray, t: float, speed: float, length: float, c: int) -> np.ndarray:
    """s_l of the windows with these ids at time t [s-units]."""
    return speed * t + (c - ids.astype(float)) * length
