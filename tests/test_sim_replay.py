"""The replay's eased clock: from rest to rest, at the recording's pace between."""

import numpy as np
import pytest

from slam.sim.replay import eased_clock


@pytest.mark.parametrize(("length", "ease"), [(11.4, 1.0), (3.0, 0.5)])
def test_the_eased_clock_starts_and_ends_at_rest_and_keeps_pace_between(length, ease):
    h = 0.02
    n = round((length + ease) / h) + 1
    s = eased_clock(n, h, length, ease)
    rate = np.gradient(s, h)
    assert s[0] == 0.0 and s[-1] == pytest.approx(length)
    assert np.all(np.diff(s) >= 0)
    assert rate[0] < 1e-3 and rate[-1] < 1e-3
    t = h * np.arange(n)
    middle = (t > ease + h) & (t < t[-1] - ease - h)
    np.testing.assert_allclose(rate[middle], 1.0, atol=2e-3)  # the recording's own pace
