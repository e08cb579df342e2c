"""The loading protocol: start ramp and elastic speed-up (issue 6)."""

import math

import pytest

from dem_size.experiment.compression import Loading, speed_factor


def test_speed_factor_ramps_boosts_and_fades():
    t_ramp = 2.0
    assert speed_factor(0.5, t_ramp, 4.0, math.inf) == pytest.approx(0.25 * 4.0)
    assert speed_factor(5.0, t_ramp, 4.0, math.inf) == 4.0  # elastic: 4 times faster
    # after the first break at t = 10 the factor falls linearly to 1 over t_ramp
    assert speed_factor(10.0, t_ramp, 4.0, 10.0) == 4.0
    assert speed_factor(11.0, t_ramp, 4.0, 10.0) == pytest.approx(2.5)
    assert speed_factor(12.0, t_ramp, 4.0, 10.0) == 1.0
    assert speed_factor(50.0, t_ramp, 4.0, 10.0) == 1.0
    # without a ramp the change is immediate, and a factor of 1 is the plain rate
    assert speed_factor(10.5, 0.0, 4.0, 10.0) == 1.0
    assert speed_factor(0.5, t_ramp, 1.0, math.inf) == pytest.approx(0.25)


def test_loading_refuses_a_slow_down_before_the_first_break():
    with pytest.raises(ValueError, match="elastic_rate_factor"):
        Loading(elastic_rate_factor=0.5)
