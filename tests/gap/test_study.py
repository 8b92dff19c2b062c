"""The study in one call (notebook 07's computation) is the same diagnosis, and it survives the cache."""

import json

import pandas as pd

from lib import gap
from lib.gap import result as result_module
from lib.gap.model.synth import generate
from lib.workbook import cache

OPTIONS = {"n_boot": 19, "power": False, "nested": False, "robust": False, "check_cases": False}


def test_the_study_holds_its_sampler_check_and_sensitivity_and_reads_back_from_the_cache(
    accidents, vehicles, tmp_path, monkeypatch
):
    table = generate(accidents, vehicles, "none", seed=3)[0]
    calls = []

    def one_row_sensitivity(design, start, space, n_jobs=1):  # the real one refits every hypothesis ~30x
        calls.append(design.n)
        effect, scope, p = space.headline()
        return pd.DataFrame(
            [{"change": "none (Laplace's evidences)", "effect": effect, "scope": scope, "probability": p}]
        )

    monkeypatch.setattr(result_module, "answer_sensitivity", one_row_sensitivity)
    first = cache.cached_call(
        gap.checked_diagnosis, table, vehicles, cache_dir=tmp_path, nlive=25, seed=2, n_jobs=-1, **OPTIONS
    )
    diag = first.value
    assert not first.from_cache and calls == [len(table)]
    # Both were computed in the call: asking again neither refits nor samples.
    assert {"checked_space", "sensitivity"} <= set(diag.__dict__)
    assert diag.sampler_checked(nlive=25, seed=2) is diag.__dict__["checked_space"]
    assert set(diag.answer_space.hypotheses["evidence_from"]) <= {"laplace", "sampler"}
    again = cache.cached_call(
        gap.checked_diagnosis, table, vehicles, cache_dir=tmp_path, nlive=25, seed=2, n_jobs=2, **OPTIONS
    )
    assert again.from_cache and again.key == first.key and calls == [len(table)]  # n_jobs is not in the key
    assert json.dumps(again.value.to_json(), sort_keys=True) == json.dumps(diag.to_json(), sort_keys=True)
    other = cache.call_key(gap.checked_diagnosis, (table, vehicles), {"nlive": 50, "seed": 2, **OPTIONS})
    assert other != first.key  # the sampler's live points are in the key
