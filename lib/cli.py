"""Command line: ``python -m lib <command> ...``.

Bad input (``DataError``) prints one line ``error: ...`` on stderr and exits
with status 2; nothing is written. Input read after a normalisation (a ``;``
separator, blank lines, spaces around values: ``DataWarning``) prints one line
``warning: ...`` per normalisation on stderr, always.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import warnings
from pathlib import Path

import pandas as pd

from lib.case import (
    BRAKED_WHEELS,
    BUT_FOR_FRICTION,
    BUT_FOR_SPEED_KMH,
    Conventions,
    SpeedUnit,
    Uncertainty,
    accident_from_table,
    case_study,
    evidence_from,
    reaction_from,
)
from lib.case.provenance import reproducing_command, run_identity
from lib.case.speeds import SPEED_UNITS
from lib.data import (
    DataError,
    DataWarning,
    jsonable,
    load_accidents,
    load_vehicles,
    refuse_overwrite,
    require_winter_surfaces,
    resolve_path,
    write_atomic,
)
from lib.gap import diagnose, effects
from lib.gap.model.misspecify import MISSPECIFICATIONS
from lib.gap.model.synth import generate, write_table
from lib.gap.validation import contaminated, sbc, wrong_models
from lib.gap.validation.campaign import run_campaign
from lib.gap.validation.scoring import summarize
from lib.targets import SBC_RUNS
from lib.tarm import reconstruct
from lib.traditional import traditional_table
from lib.vehicle import vehicles_from_table
from lib.workbook.bench import run as run_bench
from lib.workbook.cache import CACHE_DIR, cached_call
from lib.workbook.report import build_report, case_page, export_html, print_pdf, refresh_notebooks
from lib.workbook.stress import KEYS as STRESS_KEYS
from lib.workbook.stress import run_stress

__all__ = ["build_parser", "main"]


SCENARIOS = ("menu", "sbc", "contaminated", "wrong-models")
"""The campaign's scenarios (``campaign --scenario``; ``all`` runs each in turn)."""


def print_json(value):
    print(json.dumps(jsonable(value), indent=2, allow_nan=False))


def records(frame):
    """DataFrame rows as JSON-ready dicts."""
    return [jsonable(dict(row)) for row in frame.to_dict(orient="records")]


def _add_data(parser):
    parser.add_argument("--data", default=None, help="accident table (default data/accidents.csv)")
    parser.add_argument("--vehicles", default=None, help="vehicle table (default data/vehicles.csv)")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")


def _load(args, winter_only=None):
    """The tables of a command; ``winter_only`` (the method's name): refuse a surface but icy or snowy."""
    accidents = load_accidents(args.data)
    if winter_only:
        require_winter_surfaces(accidents, winter_only)
    return accidents, load_vehicles(args.vehicles)


def _print_cases(table, as_json):
    """A per-case result table: JSON records, or text with each flag shown by its name."""
    if as_json:
        print_json(records(table))
        return
    shown = table.assign(flags=[", ".join(f.split(":")[0] for f in fl) for fl in table["flags"]])
    print(shown.to_string(index=False, float_format=lambda x: f"{x:.3f}"))


def cmd_traditional(args):

    accidents, vehicles = _load(args)
    _print_cases(traditional_table(accidents, vehicles), args.json)
    return 0


def cmd_reconstruct(args):

    accidents, vehicles = _load(args)
    _print_cases(reconstruct(accidents, vehicles, seed=args.seed, progress=True), args.json)
    return 0


def cmd_diagnose(args):

    accidents, vehicles = _load(args, winter_only="the diagnosis")
    diag = diagnose(
        accidents,
        vehicles,
        n_boot=args.bootstrap,
        seed=args.seed,
        n_jobs=args.jobs,
        progress=True,
        prior_none=args.prior_none,
        credible_level=args.credible_level,
        power=not args.no_power,
    )
    if args.sampler:
        diag.sampler_checked(seed=args.seed, n_jobs=args.jobs)
    if args.json:
        print_json(diag.to_json())
        return 0
    print(diag.summary())
    cal = diag.calibration
    print(
        f"detection: log summed Bayes factor {cal.statistic:.2f}, p = {cal.p_value:.3f} "
        f"({cal.null_statistics.size} of at most {cal.n_max} null tables)"
    )
    print(diag.gap.ranking.to_string(index=False, float_format=lambda x: f"{x:.3f}"))
    return 0


def cmd_synth(args):
    accidents, vehicles = _load(args, winter_only="the generator")
    try:
        table, truth, latents = generate(
            accidents,
            vehicles,
            args.effect,
            args.magnitude,
            n=args.n,
            seed=args.seed,
            noise_scale=args.noise_scale,
            kind=args.design,
            misspecify=args.misspecify,
        )
    except (ValueError, RuntimeError) as exc:
        raise DataError(f"synth: {exc}") from None
    out, truth_path = write_table(table, truth, latents, args.out, force=args.force)
    print(f"wrote {out} ({len(table)} accidents) and {truth_path} (the withheld truth)")
    return 0


def cmd_campaign(args):
    accidents, vehicles = _load(args, winter_only="the campaign")
    if args.out:
        refuse_overwrite([args.out], args.force)
    scenarios = SCENARIOS if args.scenario == "all" else (args.scenario,)
    common = {
        "seed": args.seed,
        "n_boot": args.bootstrap,
        "n": args.n,
        "n_jobs": args.jobs,
        "scheduler": args.scheduler,
    }
    out, frames, cached = {}, [], {}
    store = None if args.no_cache else CACHE_DIR

    def runs_of(scenario, function, **kwargs):  # read back when stored (by notebook 08 too)
        got = cached_call(function, accidents, vehicles, cache_dir=store, **common, **kwargs)
        cached[scenario] = got.words()
        print(f"campaign {scenario}: {got.words()}", file=sys.stderr)
        return got.value

    if "menu" in scenarios:
        results = runs_of("menu", run_campaign, n_runs=args.runs)
        summary = summarize(results)
        out.update(metrics=summary["metrics"], confusion=summary["confusion"].to_dict())
        out.update({key: summary[key] for key in ("log_skill", "brier_skill", "yardstick")})
        frames.append(results.assign(scenario="menu"))
    if "sbc" in scenarios:
        runs = runs_of("sbc", sbc.run_sbc, n_runs=args.sbc_runs)
        out["sbc"] = sbc.summarize_sbc(runs)["uniformity_p"]
        frames.append(runs.assign(scenario="sbc"))
    if "contaminated" in scenarios:
        runs = runs_of("contaminated", contaminated.run_contaminated)
        bad = contaminated.summarize_contaminated(runs)
        out["contaminated"] = {k: v for k, v in bad.items() if k != "per_error"}
        frames.append(runs.assign(scenario="contaminated"))
    if "wrong-models" in scenarios:
        runs = runs_of("wrong-models", wrong_models.run_misspecified)
        out["wrong_models"] = records(wrong_models.summarize_misspecified(runs))
        frames.append(runs.assign(scenario="wrong-models"))
    out["cache"] = cached
    if args.out:
        write_atomic(args.out, pd.concat(frames, ignore_index=True).to_csv(index=False))
    if args.json:
        print_json(out)
    else:
        print(json.dumps(jsonable(out), indent=1))
    return 0


def cmd_bench(args):
    if args.keep_report:
        refuse_overwrite([args.keep_report], False)
    result = run_bench(quick=args.quick, progress=not args.json, keep_report=args.keep_report)
    if args.json:
        print_json(result)
        return 0
    for key, target in result["targets"].items():
        value = result.get(key)
        shown = "n/a" if value is None else (f"{value:.4g}" if isinstance(value, float) else str(value))
        print(f"{key:28s} {shown:>12s}   target {target['target']:<44s} reached: {target['reached']}")
    for key in (
        "closed_form_ratio",
        "box_evals",
        "de_evals",
        "box_objective",
        "de_objective",
        "pycrash_sim_agreement_m",
        "pycrash_impact_agreement",
    ):
        print(f"{key:28s} {result.get(key)}")
    return 0


def cmd_stress(args):
    result = run_stress(args.n, args.seed)
    if args.json:
        print_json(result)
        return 0
    for key in STRESS_KEYS:
        value = result[key]
        shown = "n/a" if value is None else (f"{value:.4g}" if isinstance(value, float) else str(value))
        print(f"{key:24s} {shown}")
    return 0


def _conventions(args):
    post = args.struck_post
    try:
        post = float(post)
    except ValueError:
        pass
    return Conventions(
        braking_distance=args.braking_distance,
        grade_pct=args.grade,
        buildup_s=args.buildup,
        drag=args.drag,
        braked_wheels=args.braking_efficiency,
        struck_post=post,
    )


def _uncertainty(args):
    load = (0.0, 0.0) if args.no_load else tuple(args.load) if args.load else Uncertainty().extra_load_kg
    return Uncertainty(extra_load_kg=load)


def case_parameters(args, accidents, vehicles, run):
    """Notebook 10's parameters for the page of this command (the same inputs, the same run)."""
    return {
        "case": args.case,
        "data_path": str(Path(accidents.attrs["source"]).resolve()),
        "vehicles_path": str(Path(vehicles.attrs["source"]).resolve()),
        "friction": args.friction,
        "test_skid": args.test_skid,
        "test_skid_distance": args.test_skid_distance,
        "surface_friction": args.surface_friction,
        "grade_pct": args.grade,
        "braking_distance": args.braking_distance,
        "buildup_s": args.buildup,
        "drag": args.drag,
        "braked_wheels": args.braking_efficiency,
        "struck_post": args.struck_post,
        "mass_striking_kg": args.mass_striking,
        "mass_struck_kg": args.mass_struck,
        "load_kg": list(_uncertainty(args).extra_load_kg),
        "reaction_time": args.reaction_time,
        "units": args.units,
        "samples": args.samples,
        "seed": args.seed,
        "but_for_slower_kmh": args.but_for_speed or [BUT_FOR_SPEED_KMH],
        "but_for_limit_kmh": args.but_for_limit or [],
        "but_for_friction": args.but_for_friction or [BUT_FOR_FRICTION],
        "coverage_per_surface": 0,
        "planar_coverage_accidents": 0,
        "run": run,
    }


def cmd_case(args, argv=None):

    conventions = _conventions(args)
    uncertainty = _uncertainty(args)
    units = SpeedUnit(args.units)
    reaction_from(args.reaction_time)  # refused before anything is read or computed
    refuse_overwrite([p for p in (args.html, args.pdf) if p], args.force)
    accidents, vehicles = _load(args)
    accident = accident_from_table(accidents, args.case)
    evidence = evidence_from(
        accident.surface,
        friction=args.friction,
        test_skid=args.test_skid,
        surface_friction=args.surface_friction,
        test_skid_reads=args.test_skid_distance,
    )
    options = dict(
        evidence=evidence,
        conventions=conventions,
        uncertainty=uncertainty,
        samples=args.samples,
        seed=args.seed,
        but_for_slower_kmh=args.but_for_speed or (BUT_FOR_SPEED_KMH,),
        but_for_limit_kmh=args.but_for_limit or (),
        but_for_friction=args.but_for_friction or (BUT_FOR_FRICTION,),
        reaction_time=args.reaction_time,
    )
    result = case_study(
        accidents,
        vehicles,
        args.case,
        mass_striking_kg=args.mass_striking,
        mass_struck_kg=args.mass_struck,
        **options,
    )
    cars = vehicles_from_table(vehicles)
    result.run = run_identity(result.accident, cars, options, reproducing_command(argv or sys.argv[1:]))
    summary = result.summary()
    if args.json:
        print_json(summary)
    else:
        print(result.text(units))
    if args.html or args.pdf:
        params = case_parameters(args, accidents, vehicles, result.run)
        say = sys.stderr if args.json else sys.stdout
        with tempfile.TemporaryDirectory() as folder:
            page = Path(args.html) if args.html else Path(folder) / f"case{args.case}.html"
            case_page(params, page)
            if args.html:
                print(f"wrote {page}", file=say)
            if args.pdf:
                print_pdf(page, args.pdf)
                print(f"wrote {args.pdf}", file=say)
    return 0


def cmd_report(args):

    return build_report(fast=args.fast, out=args.out, only=args.only)


def cmd_html(args):

    import nbformat

    path = resolve_path(args.notebook)
    out = Path(args.out) if args.out else path.with_suffix(".html")
    refuse_overwrite([out], args.force)
    try:
        nb = nbformat.read(str(path), as_version=4)
    except FileNotFoundError:
        raise DataError(f"{path}: file not found") from None
    except (OSError, ValueError) as exc:  # nbformat's NotJSONError and validation errors are ValueErrors
        raise DataError(f"{path}: not a notebook ({exc.__class__.__name__})") from None
    export_html(nb, out)
    print(f"wrote {out}")
    return 0


def cmd_refresh(args):

    return refresh_notebooks(only=args.only)


def build_parser():
    parser = argparse.ArgumentParser(prog="python -m lib", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("traditional", help="Traditional Method per case (paper section 2.1)")
    _add_data(p)
    p.set_defaults(func=cmd_traditional)

    p = sub.add_parser("reconstruct", help="TARM fit per case by Box's complex method (section 2.2)")
    _add_data(p)
    p.add_argument("--seed", type=int, default=0, help="seed of Box's random start")
    p.set_defaults(func=cmd_reconstruct)

    p = sub.add_parser("diagnose", help="sim-to-real gap diagnosis of an accident table")
    _add_data(p)
    p.add_argument("--bootstrap", type=int, default=39, help="null tables for the detection test")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--jobs", type=int, default=-1, help="local workers for the null and power tables (-1: all cores)"
    )
    p.add_argument(
        "--prior-none",
        type=float,
        default=None,
        help="prior probability of no effect (default: an equal share)",
    )
    p.add_argument("--credible-level", type=float, default=0.9, help="level of the credible set and limits")
    p.add_argument("--no-power", action="store_true", help="skip the power of the design (faster)")
    p.add_argument(
        "--sampler",
        action="store_true",
        help="check every hypothesis' evidence by nested sampling (minutes; the JSON's hypotheses show both)",
    )
    p.set_defaults(func=cmd_diagnose)

    p = sub.add_parser("case", help="one accident with intervals: both directions, but-for, sensitivity")
    p.add_argument("--case", type=int, required=True, help="accident number in the table")
    _add_data(p)
    evidence = p.add_mutually_exclusive_group()
    evidence.add_argument(
        "--friction", nargs=2, type=float, metavar=("LO", "HI"), help="friction range: speeds from friction"
    )
    evidence.add_argument(
        "--test-skid",
        nargs=2,
        type=float,
        metavar=("D_M", "V_KMH"),
        help="test skid of D m to rest from V km/h on the same road: speeds from friction",
    )
    evidence.add_argument(
        "--surface-friction",
        action="store_true",
        help="the published friction range of the accident's surface: speeds from friction",
    )
    p.add_argument(
        "--test-skid-distance",
        choices=["cg", "marks"],
        default="cg",
        help="the test skid's D: the test car's CG travel (default) or its marks' length (its convention)",
    )
    p.add_argument("--grade", type=float, default=0.0, metavar="PCT", help="road grade, + uphill [%%]")
    p.add_argument(
        "--braking-distance",
        choices=["cg", "marks"],
        default="cg",
        help="the braking distance is the CG's travel (the paper) or the skid marks' length",
    )
    p.add_argument("--buildup", type=float, default=0.0, metavar="S", help="brake build-up before lock [s]")
    p.add_argument("--drag", action="store_true", help="aerodynamic drag on every skid")
    p.add_argument(
        "--braking-efficiency",
        choices=list(BRAKED_WHEELS),
        default="all",
        help="which of the striking car's wheels left marks (locked); the others roll",
    )
    p.add_argument(
        "--struck-post",
        default="braked",
        metavar="SLIP|braked|rolling",
        help="the struck car after the impact: braked (locked, the paper), rolling, or a slip ratio 0-1",
    )
    p.add_argument(
        "--mass-striking", type=float, default=None, metavar="KG", help="striking car's mass as entered"
    )
    p.add_argument(
        "--mass-struck", type=float, default=None, metavar="KG", help="struck car's mass as entered"
    )
    load = p.add_mutually_exclusive_group()
    load.add_argument(
        "--load", nargs=2, type=float, metavar=("LO", "HI"), help="occupants and load, uniform [kg]"
    )
    load.add_argument("--no-load", action="store_true", help="no occupants or load beyond the masses")
    p.add_argument(
        "--reaction-time",
        nargs="+",
        default=None,
        metavar="LO HI|NAME",
        help="perception-reaction time for the but-for questions: LO HI seconds (uniform) or expected, "
        "unexpected, surprise (Green 2000)",
    )
    p.add_argument(
        "--units", choices=list(SPEED_UNITS), default="km/h", help="speeds of the text and the page"
    )
    p.add_argument("--samples", type=int, default=10_000, metavar="K", help="Monte Carlo samples")
    p.add_argument("--seed", type=int, default=0, metavar="S")
    p.add_argument(
        "--but-for-speed", type=float, action="append", metavar="KMH", help="P(avoided) were it KMH slower"
    )
    p.add_argument(
        "--but-for-limit", type=float, action="append", metavar="KMH", help="P(avoided) at most KMH"
    )
    p.add_argument(
        "--but-for-friction",
        type=float,
        action="append",
        metavar="DMU",
        help="P(avoided) on a road DMU grippier",
    )
    p.add_argument("--html", default=None, metavar="OUT", help="write the one-page case report")
    p.add_argument(
        "--pdf", default=None, metavar="OUT", help="write the same page as a PDF (headless Chromium)"
    )
    p.add_argument("--force", action="store_true", help="overwrite --html and --pdf")
    p.set_defaults(func=cmd_case)

    p = sub.add_parser("synth", help="synthetic accident table with a withheld effect")
    p.add_argument("--effect", required=True, choices=["none", *effects.MENU, *effects.OUTSIDE_MENU])
    p.add_argument("--magnitude", type=float, default=None, help="default: middle of the realistic range")
    p.add_argument("--n", type=int, default=18, help="accidents (a multiple of 18 keeps Table 1's design)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--noise-scale", type=float, default=1.0, help="distance noise relative to 0.1 m")
    p.add_argument("--design", choices=["table1", "random"], default=None)
    p.add_argument(
        "--misspecify",
        choices=["none", *MISSPECIFICATIONS],
        default="none",
        help="a wrong nuisance model of the truth (the campaign's misspecifications)",
    )
    p.add_argument("--out", required=True, help="CSV to write (the truth goes to OUT.truth.json)")
    p.add_argument("--force", action="store_true", help="overwrite existing files")
    p.add_argument("--data", default=None, help="table whose design is used (default data/accidents.csv)")
    p.add_argument("--vehicles", default=None)
    p.set_defaults(func=cmd_synth)

    p = sub.add_parser("campaign", help="withheld-effect campaign (blind runs of the diagnosis)")
    p.add_argument("--runs", type=int, default=200, help="blind runs of the menu scenario")
    p.add_argument("--scenario", choices=(*SCENARIOS, "all"), default="all")
    p.add_argument("--sbc-runs", type=int, default=SBC_RUNS, help="runs of simulation-based calibration")
    p.add_argument("--n", type=int, default=18)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--bootstrap", type=int, default=19)
    p.add_argument("--jobs", type=int, default=-1, help="local workers (-1: all cores)")
    p.add_argument("--scheduler", default=None, help="Dask scheduler address (tcp://host:port)")
    p.add_argument("--out", default=None, help="CSV of the runs")
    p.add_argument("--force", action="store_true", help="overwrite --out")
    p.add_argument("--no-cache", action="store_true", help="compute every run, read and store nothing")
    p.add_argument("--json", action="store_true")
    p.add_argument("--data", default=None)
    p.add_argument("--vehicles", default=None)
    p.set_defaults(func=cmd_campaign)

    p = sub.add_parser("bench", help="benchmarks: speed against solve_ivp, the closed form and pycrash")
    p.add_argument("--quick", action="store_true", help="fewer repeats, no 200-run campaign")
    p.add_argument("--json", action="store_true")
    p.add_argument("--keep-report", metavar="DIR", help="keep the timed full report in DIR (must not exist)")
    p.set_defaults(func=cmd_bench)

    p = sub.add_parser("stress", help="random accidents end to end over a wide range: does any phase stall?")
    p.add_argument("--n", type=int, default=10_000, help="accidents to simulate")
    p.add_argument("--seed", type=int, default=0, help="seed of the draw")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_stress)

    p = sub.add_parser("report", help="execute every numbered notebook and build reports/")
    p.add_argument("--fast", action="store_true", help="use each notebook's fast parameter set")
    p.add_argument("--out", default=None, help="report folder (default reports/)")
    p.add_argument("--only", nargs="*", default=None, help="notebook name prefixes to run")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("html", help="an executed notebook as the report's HTML page (opens offline)")
    p.add_argument("notebook", help="executed notebook (.ipynb)")
    p.add_argument("--out", default=None, help="page to write (default: beside the notebook, .html)")
    p.add_argument("--force", action="store_true", help="overwrite an existing page")
    p.set_defaults(func=cmd_html)

    p = sub.add_parser("refresh", help="re-execute notebooks in place with stored parameters (text outputs)")
    p.add_argument("--only", nargs="*", default=None, help="notebook name prefixes")
    p.set_defaults(func=cmd_refresh)
    return parser


def _show_warning(message, category, filename, lineno, file=None, line=None, _default=warnings.showwarning):
    """A DataWarning as one line ``warning: ...`` on stderr; any other warning as Python shows it."""
    if issubclass(category, DataWarning):
        print(f"warning: {message}", file=sys.stderr)
    else:
        _default(message, category, filename, lineno, file, line)


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    with warnings.catch_warnings():
        # What the loader normalised is part of the output: shown even under PYTHONWARNINGS=ignore.
        warnings.simplefilter("always", DataWarning)
        warnings.showwarning = _show_warning
        try:
            if args.func is cmd_case:
                return cmd_case(args, argv)
            return args.func(args)
        except DataError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
