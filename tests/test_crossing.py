"""first_time: the first crossing, and a failure when there is none (which argmax hides)."""

from __future__ import annotations

import numpy as np
import pytest

from tests.crossing import first_time


def test_the_first_crossing_is_found() -> None:
    t = np.linspace(0.0, 10.0, 101)
    assert first_time(t, t >= 4.05) == pytest.approx(4.1)
    assert first_time(t, np.sin(t) < -0.5) == pytest.approx(3.7)


def test_a_threshold_never_reached_fails() -> None:
    t = np.linspace(0.0, 10.0, 101)
    assert t[np.argmax(t > 20.0)] == 0.0  # the idiom this replaces would report 0 s
    with pytest.raises(AssertionError, match="90 % of the step is never reached"):
        first_time(t, t > 20.0, "90 % of the step")
