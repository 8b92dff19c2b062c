"""One accident with a gross recording error (lib.gap.validation.contaminated)."""

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lib.data import DISTANCE_STEP_M
from lib.gap import effects
from lib.gap.validation import contaminated
from lib.gap.validation.contaminated import GROSS_ERRORS, POST_IMPACT, contaminate


@settings(max_examples=40, deadline=None)
@given(st.sampled_from(list(GROSS_ERRORS)), st.integers(0, 2**32 - 1))
def test_a_gross_error_spoils_one_accident_and_leaves_the_table_it_was_given(accidents, kind, seed):
    before = accidents.copy()
    spoilt, case = contaminate(accidents, kind, np.random.default_rng(seed))
    pd.testing.assert_frame_equal(accidents, before)  # the input is not modified
    changed = (spoilt != accidents).any(axis=1)
    assert set(spoilt.loc[changed, "case"]) <= {case}
    row, old = spoilt[spoilt["case"] == case].iloc[0], accidents[accidents["case"] == case].iloc[0]
    d_new, d_old = row[list(POST_IMPACT)].to_numpy(float), old[list(POST_IMPACT)].to_numpy(float)
    assert np.all(d_new >= 0) and row["braking_distance_m"] >= 0
    if kind == "post_impact_zero":
        kept = [d_new[j] == d_old[j] for j in (0, 1)]
        assert (d_new[0] == 0.0 and kept[1]) or (d_new[1] == 0.0 and kept[0])
    elif kind == "distance_off":
        assert np.isclose(np.abs(d_new - d_old).sum(), contaminated.OFFSET_M)
    elif kind == "distances_swapped":
        assert list(d_new) == list(d_old[::-1])
    else:
        halved = old["braking_distance_m"] / 2
        assert abs(row["braking_distance_m"] - halved) <= DISTANCE_STEP_M / 2 + 1e-9


def test_an_unknown_gross_error_is_refused_with_the_known_ones(accidents):
    with pytest.raises(ValueError, match="unknown gross error 'typo'; known: post_impact_zero"):
        contaminate(accidents, "typo", np.random.default_rng(0))


def test_the_plan_cycles_the_errors_over_null_and_effect_truths_and_is_seeded():
    plan = contaminated.plan_contaminated(n_null=4, n_menu=5, seed=2)
    assert [spec.effect for spec, _ in plan].count("none") == 4
    assert {spec.effect for spec, _ in plan[4:]} == set(effects.MENU)
    assert [kind for _, kind in plan[:4]] == list(GROSS_ERRORS)
    again = contaminated.plan_contaminated(n_null=4, n_menu=5, seed=2)
    assert [s.truth for s, _ in again] == [s.truth for s, _ in plan]


def paired_rows():
    """Two null and two struck_rolling runs, each clean and spoilt."""
    rows = []
    for run, truth, clean, spoilt, kind, flagged in [
        (0, "none", "none", "struck_rolling", "post_impact_zero", True),
        (1, "none", "none", "none", "distance_off", False),
        (2, "struck_rolling", "struck_rolling", "none", "distances_swapped", True),
        (3, "struck_rolling", "struck_rolling", "struck_rolling", "braking_halved", True),
    ]:
        for gross, named in ((None, clean), (kind, spoilt)):
            post = {f"posterior_{k}": 0.0 for k in ("none", *effects.MENU)}
            post[f"posterior_{named}"] = 0.8
            post["posterior_none" if named != "none" else "posterior_speed_bias"] += 0.2
            row = {"run": run, "true_effect": truth, "diagnosed": named, "gross_error": gross, **post}
            if gross is not None:
                row["contaminated_flagged"] = flagged
            rows.append(row)
    frame = pd.DataFrame(rows)
    frame["contaminated"] = frame["gross_error"].notna()
    return frame


def test_the_summary_pairs_each_spoilt_table_with_its_clean_twin():
    out = contaminated.summarize_contaminated(paired_rows())
    assert out["runs"] == 4 and out["null_runs"] == 2 and out["effect_runs"] == 2
    assert out["false_alarm_rate"] == 0.5 and out["false_alarm_rate_clean"] == 0.0
    assert out["naming_rate_clean"] == 1.0 and out["naming_rate_contaminated"] == 0.5
    assert out["naming_drop"] == 0.5 and out["flagged_rate"] == 0.75
    assert out["truth_probability_clean"] == pytest.approx(0.8)
    assert out["truth_probability_contaminated"] == pytest.approx((0.0 + 0.8) / 2)
    lo, hi = out["false_alarm_rate_interval"]
    assert lo < 0.5 < hi
    per = out["per_error"].set_index("gross_error")
    assert per.loc["post_impact_zero", "false_alarms"] == 1
    assert per.loc["distances_swapped", "named_clean"] == 1
    assert per.loc["distances_swapped", "named_contaminated"] == 0 and per["flagged"].sum() == 3


@pytest.mark.slow
def test_a_small_contaminated_campaign_diagnoses_each_table_twice_and_checks_the_spoilt_accident(
    accidents, vehicles
):
    runs = contaminated.run_contaminated(accidents, vehicles, n_null=1, n_menu=1, seed=3, progress=False)
    assert len(runs) == 4 and list(runs["contaminated"]) == [False, True, False, True]
    spoilt = runs[runs["contaminated"]]
    assert spoilt["contaminated_case"].between(1, 18).all()
    assert spoilt["contaminated_p"].between(0, 1).all()
    assert list(spoilt["contaminated_flagged"]) == list(spoilt["contaminated_p"] < 0.01)
    out = contaminated.summarize_contaminated(runs)
    assert out["runs"] == 2 and 0.0 <= out["flagged_rate"] <= 1.0
