"""The closing "Found" sections: every number from the inputs, every case list complete."""

from types import SimpleNamespace

import pandas as pd
import pytest

from lib.workbook import closing
from lib.workbook.explorer import Settings


def accidents(n=4, speeds=(30, 40, 20, 30)):
    return pd.DataFrame(
        {
            "case": range(1, n + 1),
            "surface": ["icy", "icy", "snowy", "icy"][:n],
            "striking_type": ["sedan", "wagon", "sedan", "sedan"][:n],
            "striking_speed_kmh": list(speeds)[:n],
            "braking_distance_m": [16.2, 35.4, 6.0, 9.6][:n],
            "striking_post_impact_m": [0.5, 0.0, 0.3, 1.0][:n],
            "struck_type": ["sedan", "sedan", "van", "sedan"][:n],
            "struck_speed_kmh": [0, 0, 0, 0][:n],
            "struck_post_impact_m": [0.8, 5.5, 0.3, 1.2][:n],
        }
    )


def test_found_01_counts_and_medians_follow_the_table():
    acc = accidents()
    rounding = pd.DataFrame(
        {
            "speed_kmh": [30, 40, 20, 30],
            "mu_low": [0.1, 0.2, 0.05, 0.1],
            "mu": [0.2, 0.4, 0.1, 0.2],
            "mu_high": [0.3, 0.5, 0.15, 0.25],
            "e_low": [0.1] * 4,
            "e_high": [0.1] * 4,
        }
    )
    text = closing.found_01(acc, rounding)
    assert "4 accidents, 3 on icy and 1 on snowy roads" in text
    assert "striking cars 3 sedans and 1 wagon" in text and "struck cars 3 sedans and 1 van" in text
    assert "every struck car at rest" in text
    assert "0.40 m (striking car) and 1.00 m (struck car)" in text
    assert "median 87 % (up to 100 %, at 20 and 30 km/h)" in text  # spreads 1, 0.75, 1, 0.75
    assert "unchanged to 1e-12" in text
    moved = closing.found_01(acc.assign(struck_speed_kmh=[0, 5, 0, 5]), rounding.assign(e_high=0.2))
    assert "struck car moving in cases 2 and 4" in moved and "moves by up to 0.1" in moved


def tm_table():
    return pd.DataFrame(
        {
            "case": [1, 2, 3, 4],
            "surface": ["icy", "icy", "snowy", "icy"],
            "mu": [0.189, 0.089, 0.318, 0.1],
            "e": [0.117, 1.12, 0.0, 0.0],
            "mu_critical": [0.219, 0.100, 0.323, 0.3],
        }
    )


def test_found_02_ranges_margins_and_every_zero_case():
    sens = pd.DataFrame(
        {
            "case": [1, 2, 3, 4] * 2,
            "variant": ["a"] * 4 + ["b"] * 4,
            "mu": [0.2, 0.1, 0.3, 0.1] * 2,
            "d_mu": [0.001, 0.002, 0.004, 0.001, -0.001, 0.0, 0.0, 0.0],
            "d_e": [0.01, 0.124, 0.0, 0.0, 0.0, 0.1, 0.0, 0.0],
        }
    )
    text = closing.found_02(accidents(), tm_table(), sens, 0.10)
    assert "0.089–0.189 on icy roads, 0.318–0.318 on snowy roads" in text
    assert "by a median 0.021 (0.005 in case 3 to 0.200 in case 4)" in text
    assert "Case 2 needs `e` = 1.12 > 1" in text and "striking wagon stopped" in text
    assert "2 accidents (3 and 4) give `e = 0`; the rest 0.117–0.117" in text
    assert "±10 %" in text and "at most 0.004 (2.0 %)" in text and "at most 0.12 (case 2, where" in text
    neg = tm_table().assign(e=[-0.1, 0.5, 0.0, 0.2])
    assert "Case 1 give a negative" in closing.found_02(accidents(), neg, sens, 0.2)


def fits_table(**kw):
    base = {
        "case": [1, 2, 3],
        "rest_error_m": [0.0, 0.0158, 0.0],
        "converged": [True, True, True],
        "e": [0.1, 1.0, 0.0],
        "mu_pre_striking": [0.2, 0.0878, 0.3],
        "mu_post_striking": [0.2, 0.0878, 0.3],
        "mu_post_struck": [0.2, 0.0878, 0.3],
        "impact_speed_kmh": [11.0, 10.5, 20.0],
        "flags": [[], ["at_bound"], ["at_bound"]],
        "stage": [1, 1, 2],
    }
    base.update(kw)
    return pd.DataFrame(base)


def tm3():
    return pd.DataFrame({"case": [1, 2, 3], "mu": [0.2, 0.089, 0.3], "e": [0.1, 1.12, 0.0]})


def paper3(**kw):
    base = {
        "case": [1, 2, 3],
        "max_rest_error_m": [0.0, 0.0013, 0.0],
        "converged_runs": [0, 1, 1],
        "mu_pre_min": [0.1, 0.05, 0.2],
        "mu_pre_max": [0.2, 0.08, 0.3],
        "mu_pre_mean": [0.15, 0.06, 0.25],
    }
    for name in ("mu_post_striking", "mu_post_struck"):
        base |= {
            f"{name}_mean": [0.6, 0.4, 0.7],
            f"{name}_min": [0.1, 0.1, 0.1],
            f"{name}_max": [0.5, 0.2, 0.9],
        }
    base.update(kw)
    return pd.DataFrame(base)


def families3(e_min=(-0.5, float("nan"), -0.3)):
    return pd.DataFrame(
        {
            "case": [1, 2, 3],
            "members": [10, 0, 5],
            "mu_pre_min": [0.065, float("nan"), 0.1],
            "mu_pre_max": [0.215, float("nan"), 0.4],
            "e_min": list(e_min),
            "e_max": [0.84, float("nan"), 0.7],
            "members_e_negative": [4, 0, 2],
            "mu_post_striking_min": [0.01, float("nan"), 0.01],
            "mu_post_striking_max": [0.99, float("nan"), 0.5],
            "mu_post_struck_min": [0.01, float("nan"), 0.01],
            "mu_post_struck_max": [0.99, float("nan"), 0.99],
        }
    )


def test_found_03_every_number_from_its_inputs():
    fits = fits_table()
    compare = pd.DataFrame(
        {
            "case": [1, 2, 3],
            "box_evals": [621, 278, 1066],
            "box_objective_m": [2e-10, 1.58e-2, 3e-6],
            "de_evals": [2220, 2160, 1950],
            "de_objective_m": [1e-9, 1.58e-2, 3e-9],
        }
    )
    unknowns = pd.DataFrame(
        {
            "effect in line": ["sets", "stops", "stops", "splits", "none in line", "1 = locked"],
            "rule": ["free", "tied", "tied", "free", "free", "fixed at 1"],
        }
    )
    unknowns.attrs["observations"] = 2
    refit = fits.assign(mu_pre_striking=fits["mu_pre_striking"] + [0.01, 0.02, 0.04])
    refit["impact_speed_kmh"] = fits["impact_speed_kmh"] + [0.3, 0.2, 1.4]
    speed_fits = {
        "A1": refit,
        "A2": refit.assign(impact_speed_kmh=fits["impact_speed_kmh"] + [0.1, 0.5, 2.0]),
    }
    fam = families3()
    text = closing.found_03(fits, compare, unknowns, fam, 1, paper3(), 5, tm3(), fam, speed_fits, 0.15)
    assert "All 3 accidents fit: rest-position error below 1e-5 m in 2 and 0.016 m (case 2)" in text
    assert "278–1,066 evaluations per accident (1,965 in all)" in text
    assert "1,950–2,220 (6,330, 3.2 times as many)" in text
    assert "DE's being lower only where the optimum lies on the `e = 0` bound" in text
    assert "4 effective unknowns against 2 observations" in text
    assert "0.065–0.215 and restitution from 0.84 down to the grid's edge at -0.5 (case 2 has none)" in text
    assert "within 1.3 mm" in text and "only 2 of 15 runs" in text and "median 0.10 between 5 starts" in text
    assert "0.043 *below* the TM" in text  # means -0.05, -0.029, -0.05
    assert "**not reproduced**" in text and "including case 2, where TARM's friction is 0.0012 lower" in text
    assert "0.010–0.040 higher (mean 0.023 with `A1` and 0.023 with `A2`)" in text
    assert "0.1–2.0 km/h higher (most in case 3: 20.0 km/h becomes 21.4 with `A1` and 22.0 with `A2`)" in text
    up = closing.found_03(
        fits.assign(mu_pre_striking=fits["mu_pre_striking"] + 0.01),
        *(compare, unknowns, fam, 1, paper3(), 5, tm3(), fam, speed_fits, 0.15),
    )
    assert "**reproduced**" in up and "not reproduced" not in up


def test_found_04_stage_two_cases_and_the_claim():
    text = closing.found_04(tm3(), fits_table(), families3(), paper3(), 5)
    assert "equal the TM's friction in the 2 accidents" in text
    assert "Case 3 needed the struck car's friction freed" in text
    assert "0.01 to about 1 in 1 of 3 accidents" in text
    assert "mean differences +0.37 for the striking and +0.37 for the struck car over 5 starts" in text
    assert "far larger" in text and "median spread 0.40" in text and "**not reproduced**" in text


def test_found_05_counts_bounds_and_the_mass_cases():
    acc = accidents(3)
    tm = tm3().assign(surface="icy")
    fits = fits_table()
    variants = pd.DataFrame(
        {"max|de| TARM": [0.02, 0.0226], "max|de| TM": [0.112, 0.1244], "max|dmu| TARM": [0.011, 0.007]}
    )
    tm_sens = pd.DataFrame({"case": [1, 2, 3, 1, 2, 3], "d_e": [0.01, 0.1244, 0.0, 0.0, 0.112, 0.0]})
    text = closing.found_05(acc, tm, fits, families3(), variants, tm_sens, 0.1)
    assert "2 positive (1 of them, case 2, at the impossible 1.12), 1 exactly zero" in text
    assert "(the accidents with equal post-impact distances)" in text
    assert "holds only loosely: 1 is zero" in text
    assert "in case 2 it sits on the bound `e = 1` (rest error 16 mm)" in text
    assert "in 2 of 3 accidents (down to the grid's edge at -0.5)" in text
    assert "at most 0.023 and its pre-impact friction by at most 0.011" in text
    assert "up to 0.124, in case 2, where it equals the mass ratio; TARM's is pinned" in text


def sens6(margin=(0.03, 0.275, 0.177, 0.006)):
    m = pd.Series(margin)
    return pd.DataFrame({"case": [1, 2, 3, 4], "margin": m, "margin_low": m * 0.7, "margin_high": m * 1.4})


def test_found_06_lists_every_accident_not_prevented():
    fits = pd.DataFrame({"case": [1, 2, 3, 4], "impact_speed_kmh": [11.0, 25.9, 16.2, 5.0]})
    text = closing.found_06(sens6(), accidents(), fits, 5.0)
    assert "by 0.006 (case 4) to 0.275 (case 2), median 0.103" in text
    assert "A rise of 0.05 would have prevented 2 of the 4 accidents and a rise of 0.10 2 of 4" in text
    assert "all but cases 2 and 3, which needed 0.275 and 0.177" in text
    assert "skids of 35.4 m and 6 m ending in impacts at 26 and 16 km/h" in text
    assert "**not reproduced**" in text  # 2 of 4 is not more than half
    assert "5 km/h higher" in text and "prevented 2 and 2 accidents; 5 km/h lower, 2 and 2" in text
    most = closing.found_06(sens6((0.03, 0.275, 0.04, 0.006)), accidents(), fits, 5.0)
    assert "**agrees in part**" in most and "all but case 2," in most
    assert "**agrees**:" in closing.found_06(sens6((0.03, 0.02, 0.04, 0.006)), accidents(), fits, 5.0)


def result(error, speed):
    return SimpleNamespace(rest_error_m=error, impact_speed_kmh=speed, impacted=True, short_m=float("nan"))


@pytest.mark.parametrize("named", ["restitution_speed", "none"])
def test_found_09_numbers_from_the_runs_and_no_identifier(named):
    base = Settings(8, 30.0, 0.243, 0.243, 0.243, 0.099)
    eff = Settings(8, 30.0, 0.3, 0.3, 0.3, 0.5, effect="restitution_speed", magnitude=0.247)
    shared = [(base, result(8.24, 17.5)), (eff, result(9.21, 13.0))]
    text = closing.found_09(8, "icy", result(1e-4, 25.9), True, shared, named, [2, 8, 13, 18])
    assert "residuals below 1 mm" in text and "every TARM fit does" in text
    assert "median icy friction 0.24 and `e0 = 0.10`" in text and "hits at 17.5 km/h instead of 25.9" in text
    assert (
        "by 8.2 m" in text
        and "friction 0.30, `e0 = 0.50`" in text
        and "0.247 s/m) by 9.2 m, at 13.0 km/h" in text
    )
    assert "one of the 4 accidents" in text and "cases 2, 8, 13 and 18" in text
    assert "restitution_speed" not in text and ("named effect's" in text) == (named != "none")
    alone = closing.found_09(3, "snowy", result(0.5, 20.0), False, None)
    assert "misses the observed rest positions by 0.50 m" in alone and "No diagnosis" in alone
