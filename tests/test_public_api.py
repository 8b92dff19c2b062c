"""The declared public surface: what ``lib``, ``lib.gap``, ``lib.case`` and ``lib.tarm`` export,
``__all__`` in every module, no private name imported across modules, and one spelling of
each effect."""

import ast
import importlib
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
LIB = ROOT / "lib"
MODULES = sorted(
    ".".join(p.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
    for p in LIB.rglob("*.py")
    if p.name != "__main__.py" and p.name != "bench_peer.py"  # bench_peer runs in the peer's venv
)

GAP = {
    "ALPHA",
    "BASE",
    "CREDIBLE_LEVEL",
    "INTERVAL_LEVEL",
    "PHYSICAL",
    "PLAUSIBLE",
    "START",
    "answer",
    "CrossValidation",
    "Design",
    "Diagnosis",
    "Evidence",
    "Fit",
    "ModelPosterior",
    "NullBank",
    "Params",
    "anomalies",
    "bootstrap_null",
    "bounds",
    "breakdown",
    "campaign",
    "checked_diagnosis",
    "closing",
    "contaminated",
    "crash_tests",
    "critical_value",
    "cross_validate",
    "cross_validate_menu",
    "decide",
    "design_from_table",
    "design_power",
    "diagnose",
    "effects",
    "efficient_scores",
    "fit",
    "fit_menu",
    "fit_nested",
    "folds",
    "forward",
    "importance_log_z",
    "localise",
    "loglik",
    "loglik_and_grad",
    "lrt",
    "lrt_shares",
    "menu_evidence",
    "mixtures",
    "model_posterior",
    "next_measurement",
    "null_magnitude",
    "parameter_edges",
    "power",
    "predict",
    "prior_shares",
    "profile_interval",
    "sbc",
    "score_statistics",
    "scoring",
    "semi_oracle",
    "share_removed",
    "signatures",
    "skill",
    "speed_posterior",
    "synth",
    "text",
    "where_it_lies",
    "wrong_models",
}
CASE = {
    "BRAKED_WHEELS",
    "BRAKING_DISTANCE",
    "BUT_FOR_FRICTION",
    "BUT_FOR_SPEED_KMH",
    "CONVENTION_VARIANTS",
    "DIRECTIONS",
    "INTERVAL",
    "MIN_SAMPLES",
    "MOMENTS",
    "OUTPUTS",
    "STRUCK_POST",
    "Accident",
    "CaseResult",
    "Conventions",
    "FrictionEvidence",
    "Kinematics",
    "SpeedUnit",
    "Trajectory",
    "Uncertainty",
    "accident_from_table",
    "accident_table",
    "avoided",
    "but_for_table",
    "case_study",
    "check_options",
    "conventions_table",
    "coverage",
    "coverage_summary",
    "evidence_from",
    "first_order_index",
    "first_order_indices",
    "friction_from_speed",
    "from_simulation",
    "generator_evidence",
    "interval",
    "outline",
    "reaction_from",
    "reconstruct_case",
    "sample_inputs",
    "speed_from_friction",
    "test_skid_friction",
    "trajectory",
    "with_masses",
}


def test_lib_gap_exports_what_the_notebooks_and_the_cli_use():
    import lib.gap

    assert set(lib.gap.__all__) == GAP
    assert callable(lib.gap.diagnose)


def test_lib_case_exports():
    import lib.case

    assert set(lib.case.__all__) == CASE


def test_lib_tarm_exports():
    import lib.tarm

    assert {"reconstruct", "cases_from_table", "fit_case", "REST_TOLERANCE_M"} <= set(lib.tarm.__all__)


def test_lib_top_level_face():
    import lib

    assert set(lib.__all__) == {"CACHE_KEEP", "limit_blas_threads", "numba_cache_dir", "source_hash"}


@pytest.mark.parametrize("name", MODULES)
def test_every_module_declares_its_face(name):
    module = importlib.import_module(name)
    assert isinstance(getattr(module, "__all__", None), list), f"{name} has no __all__"
    missing = [n for n in module.__all__ if not hasattr(module, n)]
    assert not missing, f"{name}.__all__ names what it does not define: {missing}"
    assert len(set(module.__all__)) == len(module.__all__)


def _private_imports(path):
    """``from lib.x import _name`` and ``alias._name`` of an imported lib module (modules excepted)."""
    tree = ast.parse(path.read_text())
    found, aliases = [], {}
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("lib"):
            for a in node.names:
                target = ROOT.joinpath(*f"{node.module}.{a.name}".split(".")).with_suffix(".py")
                if a.name.startswith("_") and not a.name.startswith("__") and not target.exists():
                    found.append(f"from {node.module} import {a.name}")
                aliases[a.asname or a.name] = f"{node.module}.{a.name}"
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("lib"):
                    aliases[a.asname or a.name.split(".")[0]] = a.name
    for node in ast.walk(tree):
        if (
            isinstance(node, ast.Attribute)
            and isinstance(node.value, ast.Name)
            and node.value.id in aliases
            and node.attr.startswith("_")
            and not node.attr.startswith("__")
        ):
            found.append(f"{node.value.id}.{node.attr}")
    return found


def test_no_private_name_crosses_a_module():
    found = {str(p.relative_to(ROOT)): _private_imports(p) for p in LIB.rglob("*.py")}
    assert {k: v for k, v in found.items() if v} == {}


def test_no_wildcard_import_in_lib():
    for path in LIB.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                assert all(a.name != "*" for a in node.names), f"{path}: import *"


def test_effect_names_agree_everywhere():
    from lib.cli import build_parser
    from lib.gap.model import effects, layout
    from lib.ranges import MAGNITUDES

    known = set(effects.ALL)
    assert set(layout.EFFECT_CODES) == {"none", *effects.MENU, *effects.PROBES}
    assert set(MAGNITUDES) == known
    assert len(set(layout.EFFECT_CODES.values())) == len(layout.EFFECT_CODES)
    assert all(e.id == k and e.id in MAGNITUDES for k, e in effects.ALL.items())
    synth = next(
        a
        for a in build_parser()._subparsers._group_actions[0].choices["synth"]._actions
        if a.dest == "effect"
    )
    assert set(synth.choices) == {"none", *effects.MENU, *effects.OUTSIDE_MENU}


def test_import_lib_gap_loads_nothing_from_lib_case():
    code = "import sys, lib.gap; print(sorted(m for m in sys.modules if m.startswith('lib.case')))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True)
    assert out.stdout.strip() == "[]"


def _module_lines():
    return {p: len(p.read_text().splitlines()) for p in LIB.rglob("*.py")}


def test_module_sizes():
    lines = _module_lines()
    over = {str(p.relative_to(ROOT)): n for p, n in lines.items() if n > 600}
    assert over == {}, "no module in lib over 600 lines"
    gap = LIB / "gap"
    over_gap = {str(p.relative_to(ROOT)): n for p, n in lines.items() if gap in p.parents and n > 400}
    assert over_gap == {}, "no module in lib/gap over 400 lines"


def test_no_subpackage_of_gap_holds_more_than_nine_modules():
    # Nine since model/ gained its quadrature nodes (_nodes: Gauss-Hermite, and the heavy-tail rule
    # of Student-t errors), which outgrew the integrand's module.
    for sub in (LIB / "gap").iterdir():
        if sub.is_dir() and (sub / "__init__.py").exists():
            modules = [p for p in sub.glob("*.py") if p.name != "__init__.py"]
            assert len(modules) <= 9, f"{sub.name}: {len(modules)} modules"


def test_imports_run_one_way_inside_gap():
    """``model`` <- ``inference`` <- ``checks``/``answer``/``error_models`` <- ``diagnosis``/``result``
    <- ``validation``."""
    floor = {
        "model": 0,
        "inference": 1,
        "checks": 2,
        "answer": 2,
        "error_models": 2,
        "diagnosis": 3,
        "result": 3,
        "text": 3,
        "closing": 3,
        "study": 3,
        "validation": 4,
    }
    for path in (LIB / "gap").rglob("*.py"):
        part = path.relative_to(LIB / "gap").parts[0].removesuffix(".py")
        if part not in floor:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("lib.gap."):
                other = node.module.split(".")[2]
                assert floor[other] <= floor[part], f"{path.relative_to(ROOT)} imports {node.module}"
