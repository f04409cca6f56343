"""Conservative advancement: certify a segment by bounding how far a body moves against how far
it is from what it could touch, never by sampling.

A body is a set of *items*: a part against the obstacles, or a pair of parts against each other
(a rigid robot is one item; an arm one per moving shape and one per self-collision pair). The
body says, at the state it is placed at, how much further along the segment each item is sure to
stay free (:meth:`Advancing.ahead`: its distance over a bound on how fast that distance can
shrink). Each item keeps its own horizon; the segment advances to the nearest one and only the
items whose horizon has run out are measured again, so one placement serves every item due
there. An item that comes within the body's contact tolerance stops the check (blocked), so the
check always ends.

A step from a state measured at distance ``d`` (above the tolerance) goes no further than ``d``
over the item's speed, so no state in between can touch; where the next state is measured above
the tolerance too, every state in between keeps at least half of it, which absorbs the rounding
of FCL's distances.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np


class Advancing(Protocol):
    """A body being advanced along one segment ``a -> b`` (the fraction ``s`` in ``[0, 1]``).

    Threads: an advancing body belongs to one checker, so to one thread.
    """

    def start(self, a: np.ndarray, b: np.ndarray) -> int:
        """Get ready for the segment ``a -> b`` (both valid) and place the body at ``a``: the
        number of items whose distance the motion can change (0: nothing to certify).
        """
        ...

    def place(self, s: float) -> None:
        """Put the body at fraction ``s`` of the segment."""
        ...

    def ahead(self, k: int, rest: float) -> float:
        """How much further (as a fraction of the segment) item ``k`` stays free from where the
        body is placed; ``math.inf`` when nothing in the ``rest`` of the segment can bring it into
        contact, negative when it is within the contact tolerance now.
        """
        ...


def advance(body: Advancing, a: np.ndarray, b: np.ndarray) -> bool:
    """Is the motion of ``body`` along ``a -> b`` free (``a`` and ``b`` valid)? See the module
    docstring.
    """
    items = body.start(a, b)
    if not items:
        return True
    horizon = [0.0] * items
    s = last = 0.0
    while True:
        rest = 1.0 - s
        # Items that run out before the next step would come (as far again as the last one)
        # are measured now, so that one placement serves several.
        due = s + (s - last)
        for k in range(items):
            if horizon[k] > due:
                continue
            ahead = body.ahead(k, rest)
            if ahead < 0.0:
                return False
            horizon[k] = s + ahead  # inf: settled for the rest of the segment
        last, s = s, min(horizon)
        if s >= 1.0:
            return True
        body.place(s)
