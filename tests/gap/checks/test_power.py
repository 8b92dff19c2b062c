"""What the design could have seen (lib.gap.checks.power)."""

import numpy as np

from lib.gap.checks.power import accidents_for, named
from lib.gap.inference.posterior import prior_shares


def test_accidents_for_90_percent_follows_the_noncentral_chi_square():
    from scipy.stats import ncx2

    lr_top = np.full(8, 6.0)  # lambda = 5 at the design's 18 accidents
    n = accidents_for(0.9, lr_top, excess=np.zeros(8), critical=3.0, n_design=18)
    assert n > 18 and ncx2.sf(6.0, 1, 5.0 * n / 18) >= 0.9 > ncx2.sf(6.0, 1, 5.0 * (n - 1) / 18)
    assert accidents_for(0.9, np.full(8, 60.0), np.zeros(8), 3.0, 18) == 18  # the design suffices
    assert accidents_for(0.9, np.full(8, 0.5), np.zeros(8), 3.0, 18) is None  # no growth: never
    assert accidents_for(0.9, np.full(8, 1.02), np.zeros(8), 3.0, 18) is None  # more than 1,000


def test_named_follows_the_decision_rule_at_the_design_s_critical_value():
    log_bf = {"none": 0.0, "struck_rolling": 2.0, "lockup_delay": 0.0}
    even = prior_shares(["struck_rolling", "lockup_delay"])
    assert named(log_bf, statistic=3.0, critical=2.5, prior=even) == "struck_rolling"
    assert named(log_bf, statistic=2.5, critical=2.5, prior=even) == "none"  # must exceed it
    assert named(log_bf, statistic=float("nan"), critical=2.5, prior=even) == "none"
    sceptic = prior_shares(["struck_rolling", "lockup_delay"], 0.95)  # the baseline still more probable
    assert named(log_bf, statistic=3.0, critical=2.5, prior=sceptic) == "none"


def test_the_power_table_has_a_row_per_effect_with_its_range_and_nan_where_no_curve_crosses():
    from lib.gap.checks.power import power_table
    from lib.gap.model import effects

    power = {
        eid: {
            "at_top": 0.25 * k,
            "at_top_interval": (0.1, 0.9),
            "magnitude_50": None if k % 2 else 0.1 * k,
            "magnitude_90": None,
            "accidents_for_90": 40 if k == 0 else None,
        }
        for k, eid in enumerate(effects.MENU)
    }
    limits = {eid: 0.01 * k for k, eid in enumerate(effects.MENU)}
    table = power_table(power, limits)
    assert table["effect"].tolist() == list(effects.MENU)
    first = table.iloc[0]
    assert (first["range_low"], first["range_high"]) == effects.get(first["effect"]).realistic
    assert table["at_top"].tolist() == [0.25 * k for k in range(len(effects.MENU))]
    assert table["upper_90"].tolist() == [limits[e] for e in effects.MENU]
    assert table["magnitude_50"].isna().tolist() == [bool(k % 2) for k in range(len(effects.MENU))]
    assert table["magnitude_90"].isna().all() and table["accidents_for_90"].tolist()[0] == 40
