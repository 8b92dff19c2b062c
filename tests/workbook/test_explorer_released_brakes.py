"""The explorer's "released brakes" slider (the struck car's slip ratio) over its whole range."""

from dataclasses import replace

import numpy as np
import pytest

from lib.workbook import explorer
from lib.workbook.panel import Explorer

# The closed-form tail of the last 2 cm/s is exact for a sliding wheel; for one that partly
# adheres it is within 0.5 mm of an integration down to 1e-6 m/s (lib.vehicle), so distances along
# the slider are compared to 0.1 mm.
TAIL_M = 1e-4


@pytest.fixture(scope="module")
def panel(accidents, vehicles):
    return Explorer(accidents, vehicles, case=1)  # the TM estimates: no fit needed


def _positions(slider):
    return np.round(np.arange(slider.min, slider.max + 0.5 * slider.step, slider.step), 12)


def _check_along_the_slider(distances, locked):
    # Released brakes never stop the struck car shorter than locked ones (same friction), and the
    # more they are released the farther it goes; free rolling (0) leaves only rolling resistance.
    assert distances.min() >= locked - 1e-9
    assert np.all(np.diff(distances) <= TAIL_M)
    assert distances[0] > 2 * locked


def test_the_slider_works_over_its_whole_range(panel):
    panel.load("TM")
    locked = panel.result.struck_rest_m
    distances = []
    for slip in _positions(panel.w_slip):
        panel.w_slip.value = float(slip)
        assert panel.result.ok, f"slip {slip}: {panel.result.reason}"
        assert panel.result.settings.struck_slip == pytest.approx(slip)
        distances.append(panel.result.struck_rest_m)
    _check_along_the_slider(np.array(distances), locked)
    panel.w_slip.value = 1.0
    assert panel.result.struck_rest_m == locked


@pytest.mark.parametrize("case", range(1, 19))
def test_every_accident_over_the_slider_range(panel, case):
    # The slider's simulation (explore) at every position, for each accident's TM estimate with
    # e held at 1 as the restitution slider holds it (the TM's e exceeds 1 in cases 2 and 7).
    tm = panel.estimates[(case, "TM")]
    settings = replace(tm, e=min(tm.e, 1.0))
    locked = explorer.explore(panel.cases[case], panel.cars, settings)
    distances = []
    for slip in _positions(panel.w_slip):
        result = explorer.explore(panel.cases[case], panel.cars, replace(settings, struck_slip=float(slip)))
        assert result.ok, f"case {case}, slip {slip}: {result.reason}"
        distances.append(result.struck_rest_m)
    _check_along_the_slider(np.array(distances), locked.struck_rest_m)
