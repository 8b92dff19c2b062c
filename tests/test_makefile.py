"""`make lab` as a dry run: the command it would run, as root and not, with LAB_ARGS."""

import os
import shutil
import subprocess

import pytest

from tests.conftest import ROOT

pytestmark = pytest.mark.skipif(shutil.which("make") is None, reason="needs make")


def lab_command(tmp_path, uid=None, *args):
    """The ``jupyter lab`` line of ``make -n lab``; ``uid``: what a stand-in ``id -u`` reports."""
    env = dict(os.environ)
    if uid is not None:
        fake = tmp_path / "bin"
        fake.mkdir(exist_ok=True)
        (fake / "id").write_text(f"#!/bin/sh\necho {uid}\n")
        (fake / "id").chmod(0o755)
        env["PATH"] = f"{fake}:{env['PATH']}"
    proc = subprocess.run(
        ["make", "-n", "lab", *args], cwd=ROOT, env=env, capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 0, proc.stderr
    (line,) = [ln for ln in proc.stdout.splitlines() if "jupyter lab" in ln]
    return line.split()


def test_lab_args_reach_jupyter_lab(tmp_path):
    words = lab_command(tmp_path, None, "LAB_ARGS=--no-browser --ip=0.0.0.0 --port=8890")
    assert words[-3:] == ["--no-browser", "--ip=0.0.0.0", "--port=8890"]
    assert (
        "--notebook-dir=notebooks" in words
        and "--MappingKernelManager.default_kernel_name=winter-recon" in words
    )


def test_allow_root_only_as_root(tmp_path):
    assert "--allow-root" in lab_command(tmp_path, 0)
    assert "--allow-root" not in lab_command(tmp_path, 1000)
    # The real `id -u` of this run decides without a stand-in.
    assert ("--allow-root" in lab_command(tmp_path)) == (os.geteuid() == 0)


def test_data_reaches_the_notebooks_as_an_absolute_path(tmp_path):
    words = lab_command(tmp_path, None, "DATA=data/template.csv")
    assert words[0] == f"WINTER_RECON_DATA={ROOT / 'data' / 'template.csv'}"
    assert not any(w.startswith("WINTER_RECON_DATA") for w in lab_command(tmp_path, None))


def test_make_campaign_stores_every_scenario_and_passes_the_scheduler_on():
    def command(*args):
        proc = subprocess.run(
            ["make", "-n", "campaign", *args], cwd=ROOT, capture_output=True, text=True, timeout=60
        )
        assert proc.returncode == 0, proc.stderr
        (line,) = [ln for ln in proc.stdout.splitlines() if "-m lib campaign" in ln]
        return line.split()

    words = command()
    assert "--scenario" not in words and "--scheduler" not in words  # every scenario, local cores
    assert words[words.index("--out") + 1] == "reports/campaign/runs.csv"
    words = command("SCHEDULER=tcp://10.0.0.5:8786")
    assert words[words.index("--scheduler") + 1] == "tcp://10.0.0.5:8786"
