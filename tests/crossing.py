"""The first time a response reaches a threshold, for step-response tests.

`t[np.argmax(reached)]` gives t[0] when the threshold is never reached, so a bound such as
`<= 8 s` then passes for a response that never got there. `first_time` fails instead."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike


def first_time(times: ArrayLike, reached: ArrayLike, what: str = "the threshold") -> float:
    """The first of `times` where `reached` holds; an AssertionError naming `what` when it
    never does."""
    t = np.asarray(times, dtype=float)
    hit = np.asarray(reached, dtype=bool)
    assert t.shape == hit.shape, f"{t.shape} times against {hit.shape} flags"
    (index,) = np.nonzero(hit)
    assert index.size, f"{what} is never reached (last time {t[-1]:.2f} s)"
    return float(t[index[0]])
