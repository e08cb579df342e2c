"""The test protocol's ways in (an observer, the Simulation factory) and the end
friction's parse and label pair."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dem_size.config.loading import (Loading, end_friction_label, end_friction_setting,
                                     parse_end_friction)
from dem_size.core import Simulation
from dem_size.experiment.compression import run_compression
from dem_size.experiment.observers import Observer
from dem_size.specimen.packing import Packing
from helpers import lattice, params


class StopAfter(Observer):
    """Records every sample and stops the test after ``n`` of them."""

    def __init__(self, n):
        self.n, self.samples, self.started = n, [], 0

    def start(self, sim):
        self.started += 1

    def observe(self, sim, sample):
        self.samples.append(sample)
        return "enough" if len(self.samples) == self.n else None


class Counted(Simulation):
    made = 0

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        Counted.made += 1


def test_an_observer_sees_every_sample_and_can_stop_the_test():
    x, r, phase = lattice((3, 3, 4))
    stop = StopAfter(3)
    res = run_compression(Packing(x, r, phase), params(), Loading(transits_to_peak=2.0),
                          threads=1, observers=[stop], simulation=Counted)
    assert Counted.made == 1 and stop.started == 1
    assert res.attrs["stop_reason"] == "enough"
    c = res.curve
    assert len(c["step"]) == 3 and [s.step for s in stop.samples] == list(c["step"])
    assert [s.stress_mpa for s in stop.samples] == list(c["stress_mpa"])
    # the samples are one output interval apart
    assert np.all(np.diff(c["step"]) == res.attrs["output_interval_steps"])
    # the stress is the mean reaction over the nominal area: pi D^2 / 4
    d_mm = res.attrs["diameter_mm"]
    s = stop.samples[-1]
    assert s.stress_mpa == pytest.approx(0.5 * (s.top_force_n + s.bottom_force_n)
                                         / (math.pi * (d_mm * 1e-3) ** 2 / 4) / 1e6)


@pytest.mark.parametrize("value, mu", [("0", 0.0), (0.2, 0.2), (" 0.35 ", 0.35),
                                       ("fixed", math.inf), ("FIXED", math.inf)])
def test_end_friction_parses_numbers_and_fixed(value, mu):
    assert parse_end_friction(value) == mu


@pytest.mark.parametrize("value", ["-1", "inf", "nan", "steel", None])
def test_end_friction_refuses_the_rest(value):
    with pytest.raises(ValueError, match="a number >= 0 or 'fixed'"):
        parse_end_friction(value)
    assert math.isnan(parse_end_friction(value, math.nan))


def test_end_friction_label_and_setting():
    assert [end_friction_label(v) for v in (0.0, 0.2, "0.20", math.inf, "fixed", None)] == [
        "0", "0.2", "0.2", "fixed", "fixed", ""]
    assert end_friction_setting(math.inf) == "fixed" and end_friction_setting(0.2) == 0.2
    # the label reads back as the coefficient it came from
    for mu in (0.0, 0.1, 0.2, math.inf):
        assert parse_end_friction(end_friction_label(mu)) == mu
