"""The walking envs' heel strikes and step symmetry: which heel strikes an env has booked, and the
step-length and step-time symmetry indices after the latest (the asymmetry term's, ``info``'s and
``observe_symmetry``'s; the class docstring of :class:`~.walk_env.ProsthesisWalkEnv`, "Rewards")."""

from __future__ import annotations

import math
from typing import Optional

import numpy as np

from prosthesis_env.gait.metrics import GaitEvents, clean_events, step_table, symmetry_index

__all__ = ["SI_CLIP", "START_CONTACT_S", "StepSymmetry"]

SI_CLIP = 2.0  # |SI| of positive quantities never exceeds 2
#: s: a contact registered this early is the stance foot standing at reset, not a heel strike
START_CONTACT_S = 0.05


class StepSymmetry:
    """The heel strikes one env has booked, and the SIs (length, time) after the latest (None
    before both sides have stepped)."""

    def __init__(self) -> None:
        self.reset(0)

    def reset(self, n_events: int) -> None:
        """A new episode whose walker has logged ``n_events`` gait events so far."""
        self.n_events_seen = n_events
        self.last_hs_time = -math.inf
        self.si: tuple[Optional[float], Optional[float]] = (None, None)

    def update(self, walker, steps: int):
        """(side name or None, (SI_length, SI_time) or None) for a heel strike new since the last
        call; the SIs use the means of the last ``steps`` steps of each side, clipped to ±2."""
        ne = walker.n_events
        if ne == self.n_events_seen:
            return None, None
        self.n_events_seen = ne
        # the recent transitions are enough for the term's steps a side (48 rows: two steps a side)
        ev = clean_events(walker.events_array[max(0, ne - 24 * max(steps, 2)):ne].copy())
        hs = ev.heel_strikes[ev.heel_strikes[:, 0] > START_CONTACT_S]
        table = step_table(GaitEvents(hs, ev.toe_offs, ev.scuffs))
        if not len(table) or table[-1, 0] <= self.last_hs_time:
            return None, None
        self.last_hs_time = float(table[-1, 0])
        side = "prosthetic" if table[-1, 1] == 0 else "sound"
        r, l = table[table[:, 1] == 0][-steps:], table[table[:, 1] == 1][-steps:]
        if not len(r) or not len(l):
            return side, None
        si = []
        for col in (2, 3):
            x = symmetry_index(float(r[:, col].mean()), float(l[:, col].mean()))
            si.append(float(np.clip(x, -SI_CLIP, SI_CLIP)) if np.isfinite(x) else SI_CLIP)
        self.si = (si[0], si[1])
        return side, self.si
