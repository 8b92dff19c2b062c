"""The campaign scored against its withheld truths (lib.gap.validation.scoring)."""

import numpy as np
import pandas as pd
import pytest

from lib.gap import campaign, effects, scoring


def made_runs():
    """Seven hand-made campaign runs: null, menu and outside-the-menu truths beside their answers."""
    rows = [
        # true, magnitude, noise, diagnosed, oracle, credible set, posterior of the truth, truth's rank
        ("none", 0.0, 1.0, "none", "none", "none,speed_bias", 0.6, np.nan),
        ("none", 0.0, 1.0, "struck_rolling", "none", "struck_rolling", 0.3, np.nan),
        ("none", 0.0, 1.5, "none", "none", "none", 0.9, np.nan),
        ("struck_rolling", 0.8, 1.0, "struck_rolling", "struck_rolling", "struck_rolling", 0.95, 0.55),
        ("struck_rolling", 0.7, 1.0, "struck_rolling", "none", "struck_rolling,none", 0.7, 0.05),
        ("lockup_delay", 0.5, 1.0, "none", "none", "none,speed_bias", 0.05, 0.95),
        ("struck_mass", 0.3, 1.0, "none", "none", "none", np.nan, np.nan),
    ]
    frame = pd.DataFrame(
        rows,
        columns=[
            "true_effect",
            "true_magnitude",
            "noise_scale",
            "diagnosed",
            "oracle_diagnosed",
            "credible_set",
            "p_truth",
            "true_pit",
        ],
    )
    frame["in_menu"] = frame["true_effect"] != "struck_mass"
    frame["true_phase"] = frame["true_effect"].map(lambda e: None if e == "none" else effects.get(e).phase)
    frame["phase"] = frame["diagnosed"].map(lambda e: None if e == "none" else effects.get(e).phase)
    for k in campaign.MODELS:  # the truth gets p_truth, the rest of the mass goes to "none" or "speed_bias"
        frame[f"posterior_{k}"] = np.where(frame["true_effect"] == k, frame["p_truth"], 0.0)
    other = np.where(frame["true_effect"] == "none", "speed_bias", "none")
    for k in ("none", "speed_bias"):
        frame[f"posterior_{k}"] += np.where(other == k, 1 - frame["p_truth"].fillna(0.0), 0.0)
    frame["set_size"] = frame["credible_set"].str.count(",") + 1
    frame["set_mass"] = 0.9
    frame["truth_in_set"] = [
        (t in c.split(",")) if m else np.nan
        for t, c, m in zip(frame["true_effect"], frame["credible_set"], frame["in_menu"], strict=True)
    ]
    frame["true_low"] = frame["true_magnitude"] - 0.1
    frame["true_high"] = frame["true_magnitude"] + np.where(
        frame["true_effect"] == "lockup_delay", -0.05, 0.1
    )
    frame["magnitude"] = np.where(frame["diagnosed"] != "none", frame["true_magnitude"] * 1.1, np.nan)
    for col in ("gap_before_m", "baseline_floor_m", "gap_true_effect_m", "floor_true_effect_m"):
        frame[col] = 1.0
    return frame


def test_summary_scores_the_diagnosis_against_the_truth():
    frame = made_runs()
    s = scoring.summarize(frame)
    m = s["metrics"]
    assert m["false_alarm_rate_null"] == 0.5 and m["false_alarm_rate_null_high_noise"] == 0.0
    assert m["oracle_false_alarm_rate_null"] == 0.0
    assert m["right_effect_realistic"] == pytest.approx(2 / 3) and m[
        "oracle_right_effect_realistic"
    ] == pytest.approx(1 / 3)
    assert m["phase_localisation"] == 1.0
    assert m["credible_set_coverage"] == pytest.approx(4 / 6)  # the null run naming struck_rolling, lockup
    assert m["credible_set_runs"] == 6  # struck_mass is outside the menu: no model of the set can be it
    assert m["interval_coverage_90_all_effect_runs"] == pytest.approx(2 / 3)  # every effect run, named or not
    per = s["per_effect"].set_index("effect")
    assert per.loc["struck_rolling", "set_size"] == 1.5 and per.loc["struck_rolling", "oracle_right"] == 0.5
    assert per.loc["struck_rolling", "ratio_to_oracle"] == pytest.approx(2.0)
    assert s["pit"]["struck_rolling"].sum() == 2 and s["pit"]["struck_rolling"].iloc[5] == 1
    assert s["reliability"]["count"].sum() == 6 * len(campaign.MODELS)
    assert 0.0 <= m["expected_calibration_error"] <= 1.0 and m["credible_set_mass_mean"] == pytest.approx(0.9)
    assert s["confusion"].loc["lockup_delay", "none"] == 1


def test_the_closing_text_counts_this_runs_tables_and_judges_each_target_on_its_number():
    frame = made_runs()
    text = scoring.found_markdown(scoring.summarize(frame), seed=3, n_accidents=18)
    assert "**This run:** 7 blind runs on the table's design of 18 accidents, seed 3; 3 of them null" in text
    assert "1 of 2 null tables at the assumed noise named an effect (50.0%" in text
    assert "target <= 0.05: **not met**" in text and "0 of 1 at 1.5 times the noise" in text
    assert "struck_rolling right in 2 of 2 runs (semi-oracle 1" in text
    assert "named right by neither: lockup_delay" in text and "struck_mass (1 runs): none 1" in text
    # The same runs with the false alarm gone: the count and the judgement follow.
    frame.loc[1, "diagnosed"] = "none"
    cleaner = scoring.found_markdown(scoring.summarize(frame))
    assert "0 of 2 null tables at the assumed noise named an effect (0.0%" in cleaner
    assert "target <= 0.05: met" in cleaner and "seed" not in cleaner.split("\n")[0]
