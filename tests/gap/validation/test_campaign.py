"""The withheld-effect campaign (lib.gap.validation.campaign): its plan, its determinism across backends."""

import json

import numpy as np
import pandas as pd
import pytest

from lib.gap import campaign, effects
from lib.gap.validation.campaign import prior_none_of
from tests.conftest import run_cli


def test_plan_composition_and_determinism():
    specs = campaign.plan(200, seed=0)
    labels = [s.effect for s in specs]
    assert len(specs) == 200
    assert labels.count("none") == round(200 / 3)
    assert sum(label in effects.OUTSIDE_MENU for label in labels) == 16
    assert 0.1 < np.mean([s.noise_scale > 1 for s in specs]) < 0.3
    assert [s.seed for s in campaign.plan(200, seed=0)] == [s.seed for s in specs]
    for s in specs:
        if s.effect in effects.MENU:
            lo, hi = effects.get(s.effect).realistic
            assert lo <= s.magnitude <= hi


@pytest.mark.slow
def test_small_campaign_identical_serial_and_parallel(accidents, vehicles):
    serial = campaign.run_campaign(accidents, vehicles, n_runs=3, seed=4, n_boot=19, n_jobs=1, progress=False)
    parallel = campaign.run_campaign(
        accidents, vehicles, n_runs=3, seed=4, n_boot=19, n_jobs=2, progress=False
    )
    pd.testing.assert_frame_equal(serial, parallel)
    # The scores' inputs: log posteriors that are the posteriors' logs, and the semi-oracle's pick.
    for k in campaign.MODELS:
        p, log_p = serial[f"posterior_{k}"], serial[f"log_posterior_{k}"]
        assert np.all(np.isfinite(log_p)) and np.allclose(np.exp(log_p), p, rtol=1e-12, atol=0)
    assert set(serial["oracle_pick"]) <= set(campaign.MODELS)
    in_menu = serial[serial["in_menu"].astype(bool)]
    for k in ("mu_icy", "tau", "e0", "sigma_d"):  # the SBC's ranks of the shared parameters
        assert in_menu[f"pit_{k}"].between(0, 1).all()
    assert all(serial["oracle_diagnosed"].isin(["none", *serial["oracle_pick"]]))


@pytest.mark.slow
def test_dask_cluster_gives_the_serial_result(accidents, vehicles):
    distributed = pytest.importorskip("distributed")
    serial = campaign.run_campaign(accidents, vehicles, n_runs=2, seed=5, n_boot=19, n_jobs=1, progress=False)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        remote = campaign.run_campaign(
            accidents,
            vehicles,
            n_runs=2,
            seed=5,
            n_boot=19,
            scheduler=cluster.scheduler_address,
            progress=False,
        )
    pd.testing.assert_frame_equal(serial, remote)


def test_campaign_refuses_an_existing_out_before_it_runs(tmp_path):
    out = tmp_path / "runs.csv"
    out.write_text("kept\n")
    proc = run_cli("campaign", "--runs", "200", "--out", str(out))
    # Refused at once (a 200-run campaign would take minutes), one line, the file intact.
    assert proc.returncode == 2 and proc.stderr.startswith("error: ") and "not overwritten" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    assert out.read_text() == "kept\n"


def test_the_prior_of_none_is_the_share_of_null_runs_in_the_menu():
    specs = campaign.plan(30, seed=1)
    in_menu = [s for s in specs if s.effect not in effects.OUTSIDE_MENU]
    assert len(in_menu) < len(specs)  # runs outside the menu are left out of the share
    assert prior_none_of(specs) == pytest.approx(sum(s.effect == "none" for s in specs) / len(in_menu))
    assert [s.run for s in specs] == list(range(30)) and all(s.n == 18 for s in specs)
    assert all(s.magnitude == s.truth.magnitude and s.noise_scale == s.truth.noise_scale for s in specs)


@pytest.mark.slow
def test_make_campaigns_runs_are_stored_under_the_key_notebook_08_asks_for(tmp_path, monkeypatch):
    from lib import data
    from lib.gap import sbc
    from lib.workbook.cache import call_key

    monkeypatch.setenv("WORKBOOK_CACHE", str(tmp_path))
    first = run_cli("campaign", "--scenario", "sbc", "--sbc-runs", "2", "--json")
    assert first.returncode == 0, first.stderr
    again = run_cli("campaign", "--scenario", "sbc", "--sbc-runs", "2", "--json", "--jobs", "1")
    assert again.returncode == 0, again.stderr
    computed, read = json.loads(first.stdout), json.loads(again.stdout)
    # notebook 08's call, in its own words (keywords at their defaults given or left out)
    key = call_key(
        sbc.run_sbc,
        [data.load_accidents(), data.load_vehicles()],
        {"n_runs": 2, "seed": 0, "n_boot": 19, "n_jobs": -1, "progress": False},
    )
    assert computed["cache"] == {"sbc": f"computed (key {key[:12]})"}
    assert read["cache"] == {"sbc": f"from cache (key {key[:12]})"}
    assert read["sbc"] == computed["sbc"] and (tmp_path / f"{key}.joblib").exists()
    assert "--no-cache" in run_cli("campaign", "--help").stdout


@pytest.mark.parametrize("runner", ["campaign", "sbc", "contaminated", "wrong_models"])
def test_every_scenario_refuses_too_few_null_tables_before_any_run(accidents, vehicles, runner, monkeypatch):
    from lib.data import DataError
    from lib.gap import contaminated, sbc, wrong_models
    from lib.gap.validation import campaign as campaign_module

    def started(*args, **kwargs):
        raise AssertionError("a run started before the options were checked")

    for module in (campaign_module, sbc, contaminated, wrong_models):
        monkeypatch.setattr(module, "run_rows", started, raising=False)
    monkeypatch.setattr(campaign_module, "run_parallel", started)
    monkeypatch.setattr(campaign_module.semi_oracle, "calibrate", started)

    run = {
        "campaign": campaign.run_campaign,
        "sbc": sbc.run_sbc,
        "contaminated": contaminated.run_contaminated,
        "wrong_models": wrong_models.run_misspecified,
    }[runner]
    one_line = r"^bootstrap 4: the detection test at 5 % needs at least 19 null tables$"
    with pytest.raises(DataError, match=one_line):
        run(accidents, vehicles, n_boot=4, progress=False)
