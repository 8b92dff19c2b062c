"""The results cache: the same call is read back, any change to what made it is computed again."""

import shutil

import numpy as np
import pandas as pd
import pytest

from lib.workbook import cache

CALLS = []


def _summed(frame, *, scale, n_jobs=1, progress=False):
    CALLS.append((scale, n_jobs))
    return frame * scale


def _scaled_twice(frame, *, scale):
    return frame * scale * 2


@pytest.fixture
def table():
    return pd.DataFrame({"case": [1, 2, 3], "d_m": [0.0, 4.5, 12.25]})


def test_the_same_call_is_read_back_and_the_workers_do_not_change_the_key(tmp_path, table):
    CALLS.clear()
    first = cache.cached_call(_summed, table, cache_dir=tmp_path, scale=2.0, n_jobs=1)
    again = cache.cached_call(_summed, table, cache_dir=tmp_path, scale=2.0, n_jobs=4, progress=True)
    assert (first.from_cache, again.from_cache) == (False, True)
    assert first.key == again.key and len(CALLS) == 1
    pd.testing.assert_frame_equal(again.value, table * 2.0)
    assert again.words() == f"from cache (key {first.key[:12]})"
    assert first.words().startswith("computed (key ")
    assert [p.suffix for p in tmp_path.iterdir()] == [".joblib"]  # no temporary file left behind


@pytest.mark.parametrize("change", ["parameter", "table", "function"])
def test_a_change_in_what_made_the_result_gives_a_new_key(table, change):
    base = cache.call_key(_summed, [table], {"scale": 2.0})
    if change == "parameter":
        other = cache.call_key(_summed, [table], {"scale": 2.5})
    elif change == "table":
        edited = table.copy()
        edited.loc[1, "d_m"] = 4.6
        other = cache.call_key(_summed, [edited], {"scale": 2.0})
    else:
        other = cache.call_key(_scaled_twice, [table], {"scale": 2.0})
    assert other != base


def test_a_keyword_at_its_default_and_one_left_out_give_the_same_key(table):
    assert cache.call_key(_summed, [table], {"scale": 2.0}) == cache.call_key(
        _summed, [table], {"scale": 2.0, "n_jobs": 1, "progress": False}
    )
    assert cache.call_key(_with_default, [table], {}) == cache.call_key(_with_default, [table], {"runs": 200})
    assert cache.call_key(_with_default, [table], {}) != cache.call_key(_with_default, [table], {"runs": 60})


def _with_default(frame, runs=200):
    return frame.head(runs)


def test_a_dtype_or_a_package_version_gives_a_new_key(table, monkeypatch):
    flags = pd.DataFrame({"flag": [True, False]})
    base = cache.call_key(_summed, [flags], {"scale": 1.0})
    assert cache.call_key(_summed, [flags.astype(int)], {"scale": 1.0}) != base  # equal value hashes
    monkeypatch.setattr(cache, "versions", lambda: {"numpy": "0.0"})
    assert cache.call_key(_summed, [flags], {"scale": 1.0}) != base


def test_table_identity_includes_column_names(table):
    renamed = table.rename(columns={"d_m": "d1_m"})
    assert cache.call_key(_summed, [table], {"scale": 1.0}) != cache.call_key(
        _summed, [renamed], {"scale": 1.0}
    )


def test_an_edit_anywhere_in_the_sources_gives_a_new_digest(tmp_path):
    lib_copy = tmp_path / "lib"
    (lib_copy / "sub").mkdir(parents=True)
    (lib_copy / "a.py").write_text("X = 1\n")
    (lib_copy / "sub" / "b.py").write_text("Y = 2\n")
    (lib_copy / "notes.txt").write_text("not a source")
    before = cache.sources_digest(lib_copy)
    (lib_copy / "notes.txt").write_text("still not a source")
    assert cache.sources_digest(lib_copy) == before
    (lib_copy / "sub" / "b.py").write_text("Y = 3\n")
    edited = cache.sources_digest(lib_copy)
    assert edited != before
    shutil.move(lib_copy / "sub" / "b.py", lib_copy / "b.py")  # the same bytes as another module
    assert cache.sources_digest(lib_copy) != edited


def test_a_damaged_entry_is_computed_again_and_replaced(tmp_path, table):
    CALLS.clear()
    first = cache.cached_call(_summed, table, cache_dir=tmp_path, scale=3.0)
    (tmp_path / f"{first.key}.joblib").write_bytes(b"not a pickle")
    again = cache.cached_call(_summed, table, cache_dir=tmp_path, scale=3.0)
    assert not again.from_cache and len(CALLS) == 2
    third = cache.cached_call(_summed, table, cache_dir=tmp_path, scale=3.0)
    assert third.from_cache
    np.testing.assert_array_equal(third.value.to_numpy(), (table * 3.0).to_numpy())


def test_no_cache_folder_computes_every_time_and_stores_nothing(tmp_path, table):
    CALLS.clear()
    for _ in range(2):
        got = cache.cached_call(_summed, table, cache_dir=None, scale=1.0)
        assert not got.from_cache
    assert len(CALLS) == 2 and list(tmp_path.iterdir()) == []


def test_a_value_that_cannot_be_keyed_is_refused(table):
    with pytest.raises(TypeError, match="plain values"):
        cache.call_key(_summed, [table], {"scale": object()})


def test_a_new_report_keeps_the_full_campaigns_results(tmp_path):
    out, build = tmp_path / "reports", tmp_path / ".reports-build-x"
    (out / "campaign").mkdir(parents=True)
    (out / "campaign" / "summary.json").write_text('{"runs": 200}')
    build.mkdir()
    copied = cache.keep_campaign(out, build)
    assert copied == build / "campaign"
    assert (copied / "summary.json").read_text() == '{"runs": 200}'
    assert (out / "campaign" / "summary.json").exists()  # copied, not moved
    assert cache.keep_campaign(tmp_path / "no-report", build) is None
    (out / "campaign" / "summary.json.part").write_text("{")  # make campaign still writing
    later = tmp_path / ".reports-build-y"
    later.mkdir()
    assert sorted(p.name for p in cache.keep_campaign(out, later).iterdir()) == ["summary.json"]
