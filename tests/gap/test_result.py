"""What the diagnosis found (lib.gap.result): each stage's small result, the summary's text, the JSON
interface and the report's record, on hand-made stages."""

import json
import math
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from lib.csvfiles import jsonable
from lib.gap.checks.anomalies import Anomaly
from lib.gap.checks.location import breakdown
from lib.gap.checks.verdict import MISFIT_VERDICTS, VERDICT_WORDS
from lib.gap.inference.crossval import CrossValidation
from lib.gap.inference.fitting import Fit
from lib.gap.inference.null_tables import ALPHA, NullBank, Track
from lib.gap.inference.posterior import ModelPosterior, prior_shares
from lib.gap.model import effects
from lib.gap.model.likelihood import Params
from lib.gap.model.synth import generate
from lib.gap.result import (
    UNSEEN_POWER,
    VERDICT_KEYS,
    Calibration,
    Checks,
    Detection,
    Diagnosis,
    GapMeasure,
    Naming,
)
from lib.gap.text import unseen_words
from lib.ranges import BASE, START
from lib.stats import wilson
from tests.conftest import run_cli
from tests.gap.test_answer import hand_made


# Through the command line: the JSON interface of a whole diagnosis.
@pytest.mark.slow
def test_cli_diagnose_json(tmp_path, accidents, vehicles):
    table = generate(accidents, vehicles, "struck_rolling", magnitude=0.7, seed=21)[0]
    path = tmp_path / "t.csv"
    table.to_csv(path, index=False)
    proc = run_cli("diagnose", "--data", str(path), "--json", "--bootstrap", "19", "--seed", "1")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    for key in (
        "effect",
        "phase",
        "vehicle",
        "gap_before_m",
        "gap_after_m",
        "magnitude",
        "indistinguishable_from",
        "ranking",
        "posterior",
        "credible_set",
        "credible_level",
        "phase_posterior",
        "upper_limits",
        "power",
        "gap_after_nested_m",
    ):
        assert key in out
    assert sum(out["posterior"].values()) == pytest.approx(1.0)
    assert set(out["posterior"]) == {"none", *effects.MENU} and out["credible_set"][0] in out["posterior"]
    assert sum(out["phase_posterior"].values()) == pytest.approx(1.0)
    for eid, p in out["power"].items():
        assert 0.0 <= p["at_top"] <= 1.0 and set(p) == {
            "at_top",
            "at_top_interval",
            "tables_at_top",
            "magnitude_50",
            "magnitude_90",
            "accidents_for_90",
        }
        low, high = p["at_top_interval"]
        assert low <= p["at_top"] <= high and p["tables_at_top"] >= 1
        assert effects.get(eid).realistic[0] <= out["upper_limits"][eid] <= effects.get(eid).realistic[1]
    assert out["effect"] in ("none", *effects.MENU)
    # The diagnosis under a wrong model (issue 12): the misfit apart from the cause, the verdict,
    # the accidents outside the model, and the same answer with an outlier component.
    assert set(out["misfit"]) >= {"p_value", "rejected"} and 0 < out["misfit"]["p_value"] <= 1
    assert out["misfit"]["rejected"] == (out["misfit"]["p_value"] <= 0.05)
    assert out["verdict"] in ("fits", "explained", "unexplained", "undecided")
    for anomaly in out["anomalous_cases"]:
        assert set(anomaly) >= {"case", "p_value", "reconciled_by"} and anomaly["case"] in set(table["case"])
        assert all(isinstance(text, str) and text for text in anomaly["reconciled_by"])
    assert out["robust"]["verdict"] in ("fits", "explained", "unexplained", "undecided")
    assert {"effect", "misfit", "verdict", "posterior"} <= set(out["robust"])
    assert set(out["robust"]["outlier_probability"]) == {str(c) for c in table["case"]}
    assert all(0.0 <= p <= 1.0 for p in out["robust"]["outlier_probability"].values())
    assert {"name", "value", "low", "high", "unit"} <= set(out["magnitude"])
    # The one answer over effect x scope x error model, and its sensitivity (each case left out among it).
    assert sum(h["probability"] for h in out["hypotheses"]) == pytest.approx(1.0)
    assert {h["error_model"] for h in out["hypotheses"]} == {"gauss", "outlier"}
    answer = out["answer"]
    assert answer["effect"] in out["posterior"] and answer["scope"] in ("all", "share")
    assert sum(answer["error_model_probabilities"].values()) == pytest.approx(1.0)
    rows = out["sensitivity"]
    assert rows[0]["change"] == "none (Laplace's evidences)" and rows[0]["probability"] == pytest.approx(
        answer["probability"]
    )
    assert all(0.0 < r["probability"] <= 1.0 and r["effect"] in out["posterior"] for r in rows)
    left_out = {int(r["change"].split()[-1]): r for r in rows if r["change"].startswith("without")}
    assert sorted(left_out) == sorted(table["case"])
    first = (answer["effect"], answer["scope"])
    assert out["decisive_cases"] == [c for c, r in left_out.items() if (r["effect"], r["scope"]) != first]
    assert set(out["prior_limited"]) <= set(effects.MENU)
    assert len(out["ranking"]) == len(effects.MENU)
    assert all({"effect", "gap_after_m", "score"} <= set(r) for r in out["ranking"])


MENU = list(effects.MENU)


def bank(null=None):
    """19 null tables: by default all below the data's detection statistic and above its misfit."""
    tracks = {
        "detection": Track(3.0, np.zeros(19) if null is None else np.asarray(null, float), 19),
        "misfit": Track(40.0, np.full(19, 50.0), 19),
    }
    return NullBank(tracks, [], None, 19)


def predictions(d1_err, d2_err, sd=0.5):
    n = len(d1_err)
    return pd.DataFrame(
        {
            "case": np.arange(1, n + 1),
            "d1_err": d1_err,
            "d2_err": d2_err,
            "d1_sd": np.full(n, sd),
            "d2_sd": np.full(n, sd),
            "speed_err_kmh": np.full(n, 2.0),
        }
    )


def cv(effect, d1_err, d2_err, sd=0.5):
    return CrossValidation(effect, np.full(len(d1_err), -1.0), predictions(d1_err, d2_err, sd))


class FakeEvidence:
    """An effect's evidence: its log Bayes factor, and quantiles of a magnitude uniform on 0-``top``."""

    def __init__(self, log_bf, top=1.0):
        self.log_bf, self.top = log_bf, top

    def quantile(self, q):
        return q * self.top


def posterior():
    probabilities = {"none": 0.05, "struck_rolling": 0.7, "lockup_delay": 0.15}
    probabilities |= {k: 0.1 / (len(MENU) - 2) for k in MENU if k not in probabilities}
    evidences = {
        k: FakeEvidence(math.log(p / 0.05), effects.get(k).realistic[1])
        for k, p in probabilities.items()
        if k != "none"
    }
    evidences["none"] = FakeEvidence(0.0)
    return ModelPosterior(probabilities, prior_shares(MENU), evidences)


def diagnosis(anomalies=(), power=None, rests_on=(2,)):
    magnitude = {"name": "r", "value": 0.6, "low": 0.4, "high": 0.8, "unit": "-", "mle": 0.62, "level": 0.9}
    detection = Detection(
        design=SimpleNamespace(n=3, case=np.array([1, 2, 3])),
        base=Fit(Params(**START), -50.0, True, 10),
        scores=None,
        fits={},
        posterior=posterior(),
    )
    gap = GapMeasure(
        "struck_rolling",
        cv={
            "none": cv("none", [1.0, 2.0, 2.0], [2.0, 0.0, 1.0]),
            "struck_rolling": cv("x", [1.0] * 3, [0.0] * 3, 0.8),
        },
        nested=None,
        ranking=pd.DataFrame([{"effect": "struck_rolling", "gap_after_m": 1.0, "score": 2.0}]),
        rests_on=rests_on,
    )
    checks = Checks(
        misfit_p=1.0,
        effect_misfit_p=None,
        verdict="undecided",
        anomalies=list(anomalies),
        power=power,
        parameters=pd.DataFrame([{"parameter": "tau", "value": 0.3}]),
    )
    naming = Naming("struck_rolling", "post_impact", "struck", ("lockup_delay",), magnitude)
    return Diagnosis(
        detection, Calibration(bank(), {"detection": 3.0, "misfit": 40.0}, 19), naming, gap, checks
    )


def test_the_breakdown_reads_a_whole_diagnosis():
    # Notebook 07 calls breakdown on the Diagnosis itself: its cross-validation is the gap stage's.
    d = diagnosis()
    d.detection.design.surface = np.array([0, 1, 0])
    d.gap.cv["none"].predictions["speed_sd_kmh"] = 4.0
    assert d.cv is d.gap.cv
    table = breakdown(d)
    assert table["case"].tolist() == [1, 2, 3] and table["surface"].tolist() == ["icy", "snowy", "icy"]
    assert table["rest_error_m"].tolist() == pytest.approx([np.sqrt(5.0), 2.0, np.sqrt(5.0)])


def test_calibration_reads_its_bank():
    cal = Calibration(bank(), {"detection": 3.0, "misfit": 40.0}, 19)
    assert cal.p_value == pytest.approx(1 / 20) and cal.detected  # at the level: detected
    assert cal.misfit_p == pytest.approx(20 / 20) and cal.statistic == 3.0
    assert cal.null_statistics.size == 19
    one_above = Calibration(bank(null=np.r_[np.zeros(18), 5.0]), {"detection": 3.0}, 19)
    assert one_above.p_value == pytest.approx(2 / 20) and not one_above.detected


def test_the_gap_before_and_after_and_without_a_nested_choice():
    d = diagnosis()
    assert d.gap.before_m == pytest.approx(np.sqrt((5 + 4 + 5) / 3))
    assert d.gap.after_m == pytest.approx(1.0) and d.gap.floor_m == pytest.approx(0.8 * np.sqrt(2))
    assert d.gap.baseline_floor_m == pytest.approx(0.5 * np.sqrt(2))
    assert math.isnan(d.gap.nested_m) and math.isnan(d.gap.averaged_m) and math.isnan(d.gap.removed)
    nested = SimpleNamespace(gap_m=lambda: 1.0, averaged_gap_m=lambda: 1.2)
    chosen = GapMeasure("struck_rolling", d.gap.cv, nested, d.gap.ranking)
    assert chosen.removed == pytest.approx(1 - 1.0 / d.gap.before_m) and chosen.averaged_m == 1.2
    # Nothing named (or no fit of the named model): the gap after is the baseline's.
    none = GapMeasure("none", {"none": d.gap.cv["none"]}, None, d.gap.ranking)
    assert none.after_m == none.before_m and none.floor_m == none.baseline_floor_m


def power_at_top(named, tables):
    return {"at_top": named / tables, "at_top_interval": wilson(named, tables), "tables_at_top": tables}


def test_checks_name_the_effects_the_design_cannot_see_only_when_the_whole_interval_is_below_half():
    power = {
        "struck_rolling": power_at_top(18, 20),
        "speed_bias": power_at_top(2, 20),  # 10 %, interval 3-30 %: cannot see
        "lockup_delay": power_at_top(10, 20),
        "speed_friction": power_at_top(1, 4),  # 25 %, yet the interval of 1 of 4 reaches 70 %: not said
        "restitution_speed": power_at_top(6, 20),  # 30 %, interval 15-52 %: not said
    }
    chk = Checks(1.0, None, "fits", power=power)
    assert chk.unseen() == ["speed_bias"]
    assert wilson(6, 20)[1] > UNSEEN_POWER > wilson(2, 20)[1]
    assert unseen_words(chk) == (
        "speed_bias (2 of 20, 95 % interval 3%-30%): the synthetic tables at the top of each range that "
        "named it, the whole interval below one half"
    )
    assert Checks(1.0, None, "fits").unseen() == [] and unseen_words(Checks(1.0, None, "fits")) == ""


def test_the_summary_says_the_verdict_the_answer_and_what_it_rests_on():
    odd = Anomaly(5, 0.001, True, (1.1, 1.3), False, ("e 1.2 needed",))
    fine = Anomaly(6, 0.4, False, (0.1, 0.3), True, ())
    power = {"struck_rolling": power_at_top(18, 20), "speed_bias": power_at_top(2, 20)}
    text = diagnosis(anomalies=[odd, fine], power=power).summary()
    assert text.startswith(f"Sim-to-real diagnosis of the 3 accidents: {VERDICT_WORDS['undecided']} ")
    assert "detection p = 0.050" in text and "Most probable: struck_rolling (0.70)" in text
    assert "; named: struck_rolling, r 0.6 - [0.4, 0.8] (90 % credible)" in text
    assert "hardly distinguishable from lockup_delay" in text
    assert "90 % credible set: struck_rolling, lockup_delay, " in text
    assert "This design cannot see speed_bias (2 of 20, 95 % interval 3%-30%): the synthetic tables" in text
    assert "(left-out predictive p < 0.01): 5; outside every physical parameter: 5." in text
    assert "rests on case(s) 2: without it the statistic falls" in text
    assert "Gap with the model chosen" not in text  # no nested choice measured
    plain = diagnosis(rests_on=()).summary()
    assert "rests on" not in plain and "cannot see" not in plain and "does not reproduce" not in plain


def test_the_json_is_plain_and_the_record_keeps_the_index_keys():
    d = diagnosis(anomalies=[Anomaly(5, 0.001, True, (1.1, 1.3), False, ("e 1.2 needed",))])
    d.__dict__["sensitivity"] = pd.DataFrame(  # the hand-made stages have no design to refit on
        [
            {
                "change": "none (Laplace's evidences)",
                "effect": "struck_rolling",
                "scope": "all",
                "probability": 0.7,
            }
        ]
    )
    d.__dict__["space"] = hand_made()
    out = d.to_json()
    json.dumps(jsonable(out), allow_nan=False)  # as the command line prints it
    assert set(VERDICT_KEYS) <= set(out) and out["effect"] == "struck_rolling"
    # Every null misfit at 50 against the data's 40: no spread, so no margin in standard deviations.
    assert out["misfit"] == {"p_value": 1.0, "rejected": False, "margin_sd": None, "null_max": 50.0}
    assert out["alpha"] == ALPHA
    assert out["verdict_text"] == MISFIT_VERDICTS["undecided"] and out["power"] is None
    assert out["upper_limits"] == pytest.approx({k: 0.9 * effects.get(k).realistic[1] for k in MENU})
    assert out["credible_set"] == d.credible_set() and sum(out["posterior"].values()) == pytest.approx(1.0)
    assert out["anomalous_cases"][0]["case"] == 5 and out["baseline"] == {k: START[k] for k in BASE}
    before = out["gap_by_observable"]["striking_rest_m"]["before"]
    assert before == pytest.approx(np.sqrt(3)) and out["gap_by_observable"]["striking_rest_m"]["after"] == 1.0
    assert out["n_bootstrap"] == 19 and out["rests_on_cases"] == [2]
    assert (
        out["sensitivity"][0]["effect"] == "struck_rolling" and out["decisive_cases"] == []
    )  # none left out
    assert out["answer"] == hand_made().answer() and len(out["hypotheses"]) == 8
    crash = pd.DataFrame(
        [
            {
                "source": "s",
                "struck_delta_v_lo_kmh": 3.0,
                "struck_delta_v_hi_kmh": 8.0,
                "e_lo": 0.2,
                "e_hi": 0.4,
                "law_e_lo": np.nan,
                "law_e_hi": np.nan,
                "law_within": None,
                "accidents": [1],
                "accidents_agreeing": [],
            }
        ]
    )
    record = d.verdict_record("07_gap.ipynb", crash_tests=crash)
    assert record["summary"] == d.summary() and record["notebook"] == "07_gap.ipynb"
    assert jsonable({k: record[k] for k in VERDICT_KEYS}) == jsonable({k: out[k] for k in VERDICT_KEYS})
    assert record["external_check"][0]["delta_v_kmh"] == [3.0, 8.0] and "robust" not in record


def test_an_interval_at_its_ranges_far_end_is_prior_limited_and_one_at_the_null_is_not():
    d = diagnosis()
    assert d.prior_limited() == []  # uniform over 0-top: the 90 % interval ends at 0.95 of the range
    spec = effects.get("struck_rolling")
    d.posterior.evidences["struck_rolling"] = FakeEvidence(1.0, spec.realistic[1] / 0.95)
    assert d.prior_limited() == ["struck_rolling"]
    # Squeezed against the null end (0): "perhaps none", not a prior's limit.
    d.posterior.evidences["struck_rolling"] = FakeEvidence(1.0, 1e-6)
    assert d.prior_limited() == []
