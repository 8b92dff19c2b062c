"""The tests' calibration on null tables (lib.gap.inference.null_tables): the Monte Carlo test, the
sequential stop, the bootstrap's determinism."""

import numpy as np
import pytest

from lib import gap
from lib.gap.inference.null_tables import NullBank, Track, critical_value, stop_count


def test_bootstrap_identical_in_parallel_and_stops_when_settled(accidents, vehicles):
    d = gap.design_from_table(accidents, vehicles)
    base = gap.fit(d)
    observed = {"detection": 0.0, "misfit": -base.loglik}
    serial = gap.bootstrap_null(accidents, vehicles, base, observed, 19, seed=3, n_jobs=1, stop_early=False)
    parallel = gap.bootstrap_null(accidents, vehicles, base, observed, 19, seed=3, n_jobs=2, stop_early=False)
    np.testing.assert_array_equal(serial.statistics, parallel.statistics)
    assert serial.complete and serial.p_value() == pytest.approx((1 + serial.exceed) / 20)
    misfit = serial.tracks["misfit"]
    assert misfit.complete and misfit.p_value() == pytest.approx((1 + misfit.exceed) / 20)
    # Against a statistic every null table reaches, the draw stops at the first stop_count tables.
    low = gap.bootstrap_null(
        accidents, vehicles, base, {"detection": -1e9, "misfit": -1e9}, 19, seed=3, n_jobs=2
    )
    assert low.statistics.size == stop_count(19) == 1 and low.p_value() == 1.0
    np.testing.assert_array_equal(low.statistics, serial.statistics[:1])


def test_critical_value_and_stop_count():
    null = np.arange(1.0, 40.0)  # 39 null statistics
    assert gap.critical_value(null) == 38.0  # at most one null statistic may reach the data's
    assert gap.critical_value(np.arange(1.0, 20.0)) == 19.0
    assert gap.critical_value(np.arange(1.0, 10.0)) == float("inf")  # 9 tables cannot reject at 5 %
    assert stop_count(39) == 2 and stop_count(19) == 1 and stop_count(9) == 0


def test_track_p_values_complete_and_stopped_early():
    full = Track(2.5, np.array([1.0, 2.0, 3.0]), 3)
    assert full.complete and full.exceed == 1 and full.p_value() == pytest.approx(2 / 4)
    assert Track(3.0, np.array([1.0, 2.0, 3.0]), 3).exceed == 1  # a tie counts as reached
    # Stopped after 2 of 19 tables, both above: Besag and Clifford's h / k.
    early = Track(1.0, np.array([5.0, 6.0]), 19)
    assert not early.complete and early.p_value() == 1.0 and np.isnan(early.critical())
    nineteen = Track(0.0, np.arange(1.0, 20.0), 19)
    assert nineteen.critical() == critical_value(np.arange(1.0, 20.0)) == 19.0


def test_critical_value_ignores_the_order_and_follows_the_level():
    null = np.random.default_rng(0).permutation(np.arange(1.0, 20.0))
    assert critical_value(null) == 19.0 and critical_value(null, alpha=0.1) == 18.0
    assert stop_count(19, alpha=0.1) == 2


def test_the_bank_reads_its_detection_track():
    tracks = {"detection": Track(4.0, np.array([1.0, 5.0]), 19), "misfit": Track(0.0, np.zeros(19), 19)}
    bank = NullBank(tracks, [{}, {}], None, 19)
    assert bank.observed == 4.0 and bank.exceed == 1 and not bank.complete
    np.testing.assert_array_equal(bank.statistics, [1.0, 5.0])
    assert bank.p_value() == pytest.approx(1 / 2) and bank.p_value("misfit") == pytest.approx(20 / 20)


def test_the_robust_tests_null_tables_come_from_the_robust_fit(accidents, vehicles):
    # The same seed: the plain tests' table is the same whatever the robust fit, the robust tests'
    # table is drawn from the robust fit when one is given (its restitution here far from the plain one).
    from dataclasses import replace

    from lib.gap.inference.null_tables import null_table_statistics
    from lib.gap.model.likelihood import Outliers

    design = gap.design_from_table(accidents, vehicles)
    base = gap.fit(design)
    robust = replace(base.params, e0=0.45 if base.params.e0 < 0.3 else 0.02)
    seed = np.random.SeedSequence(5)
    own = null_table_statistics((accidents, vehicles, base.params, seed, Outliers(), robust))
    plain = null_table_statistics((accidents, vehicles, base.params, seed, Outliers(), None))
    again = null_table_statistics((accidents, vehicles, base.params, seed, Outliers(), robust))
    robust_keys = [k for k in own[0] if k.startswith("robust_")]
    assert robust_keys and all(own[0][k] == again[0][k] for k in own[0])  # deterministic per seed
    assert all(own[0][k] == plain[0][k] for k in own[0] if not k.startswith("robust_"))
    assert any(own[0][k] != plain[0][k] for k in robust_keys)
