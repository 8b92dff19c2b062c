"""The targets the workbook is measured against: the campaign's and the benchmark's, in one table.

Each target names the measure (a key of the campaign summary's ``metrics`` or of
``python -m lib bench --json``), the comparison, the bound and the issue that set it.
The campaign and the benchmark both read it; the report prints it beside what was reached.

>>> TARGETS["false_alarm_rate_null"].text
'<= 0.05'
>>> TARGETS["batch_sims_per_s"].reached(2e5)
True
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "CAMPAIGN_LARGE_RUNS",
    "CAMPAIGN_RUNS",
    "MISSPECIFIED_MENU_RUNS",
    "MISSPECIFIED_NULL_RUNS",
    "ORACLE_TABLES",
    "TARGETS",
    "Target",
    "of_scope",
]


@dataclass(frozen=True)
class Target:
    """One measured target.

    ``op``: ``<=``, ``>=``, ``>``, ``in`` (``bound`` a (low, high) pair) or ``about``
    (informational, never judged); ``check``: False for a bound reported as a
    robustness check only (printed in parentheses).
    """

    key: str
    scope: str  # "campaign", "misspecified", "contaminated", "sbc", "bench" or "case"
    op: str
    bound: float | tuple
    issue: str
    fmt: str = ".2f"
    check: bool = True
    unit: str = ""

    @property
    def text(self):
        """The target as the report prints it (``<= 0.05``, ``0.86-0.94``, ``about 1``)."""
        if self.op == "in":
            low, high = self.bound
            shown = f"{low:{self.fmt}}-{high:{self.fmt}}"
        elif self.op == "about":
            shown = f"about {self.bound:g}"
        else:
            shown = f"{self.op} {self.bound:{self.fmt}}"
        return shown if self.check else f"({shown})"

    def reached(self, value):
        """Whether ``value`` meets the target (None when there is no value or nothing to judge)."""
        if value is None or self.op == "about":
            return None
        if self.op == "<=":
            return bool(value <= self.bound)
        if self.op == ">=":
            return bool(value >= self.bound)
        if self.op == ">":
            return bool(value > self.bound)
        low, high = self.bound
        return bool(low <= value <= high)


TARGETS = {
    t.key: t
    for t in (
        # The withheld-effect campaign: 200 blind runs on Table 1's design (issues 4 and 11).
        Target("false_alarm_rate_null", "campaign", "<=", 0.05, "4, 11"),
        Target("false_alarm_rate_null_high_noise", "campaign", "<=", 0.05, "4", check=False),
        Target("right_effect_strong", "campaign", ">=", 0.90, "4"),
        Target("right_effect_realistic", "campaign", ">=", 0.75, "4"),
        Target("interval_coverage_90_all_effect_runs", "campaign", "in", (0.86, 0.94), "4"),
        Target("credible_set_coverage", "campaign", "in", (0.86, 0.94), "11"),
        Target("expected_calibration_error", "campaign", "<=", 0.05, "11"),
        # The yardstick at the workbook's own false-alarm rate (issue 20; issue 11 had compared the
        # two at different rates: the semi-oracle's threshold set on other tables).
        Target("equal_alarm_ratio_struck_rolling", "campaign", ">=", 0.90, "11, 20"),
        Target("equal_alarm_ratio_restitution_speed", "campaign", ">=", 0.90, "11, 20"),
        # Proper scores of the posterior over the models against the prior's (issue 20): the
        # prior returned whatever the table scores 0, and a calibration error cannot tell it.
        Target("log_skill", "campaign", ">", 0.0, "20"),
        Target("brier_skill", "campaign", ">", 0.0, "20"),
        # Simulation-based calibration (issue 20): no parameter's ranks far from uniform.
        Target("sbc_min_uniformity_p", "sbc", ">", 0.01, "20", fmt=".2f"),
        # One accident with a gross recording error in every table (issue 20).
        Target("contaminated_false_alarm_rate", "contaminated", "<=", 0.10, "20"),
        Target("contaminated_naming_drop", "contaminated", "<=", 0.10, "20"),
        Target("gap_after_true_over_floor", "campaign", "about", 1.0, "4"),
        Target("null_gap_over_floor", "campaign", "about", 1.0, "4"),
        # Under wrong nuisance models (issue 12): per misspecification, false alarms of the point
        # answer at most 10 %, or the misfit alarm fires in every run that was a false alarm.
        Target("misspecified_false_alarms", "misspecified", "<=", 0.10, "12"),
        # The benchmark (issue 6; the diagnosis' and the campaign's times as issue 11 set them).
        Target("sim_speedup_vs_solve_ivp", "bench", ">=", 50.0, "6", fmt="g"),
        Target("sim_agreement_m", "bench", "<=", 0.001, "6", fmt="g", unit="m"),
        Target("pycrash_sim_speedup", "bench", ">=", 20.0, "6", fmt="g"),
        Target("batch_sims_per_s", "bench", ">=", 1e5, "6", fmt="g"),
        Target("diagnose_18_s", "bench", "<=", 15.0, "11", fmt="g", unit="s"),
        Target("campaign_200_s", "bench", "<=", 600.0, "11", fmt="g", unit="s"),
        # The report: 12 minutes as issue 11 set it (issue 12's 120 runs under wrong models count in it).
        Target("report_s", "bench", "<=", 720.0, "11", fmt="g", unit="s"),
        Target("explorer_redraw_ms", "bench", "<=", 50.0, "6", fmt="g", unit="ms"),
        Target("peak_memory_mb", "bench", "<=", 2048.0, "6", fmt="g", unit="MB"),
        # The stress test of random accidents (issue 10): none stalls, none needs many steps, and
        # the bench's 100,000 take under 100 s.
        Target("stress_failures", "bench", "<=", 0, "10", fmt="g"),
        Target("stress_steps_p99", "bench", "<=", 2000.0, "10", fmt="g"),
        Target("stress_accidents_per_s", "bench", ">=", 1000.0, "10", fmt="g", unit="/s"),
        # The case study of one accident (issue 13): 10,000 samples in both directions within 5 s,
        # and the 90 % intervals of impact speed and speed at braking covering the truth of
        # synthetic accidents in 86-94 % of them, per surface (notebook 10, tests/case/test_validate.py).
        Target("case_10k_s", "bench", "<=", 5.0, "13", fmt="g", unit="s"),
        Target("case_coverage_90", "case", "in", (0.86, 0.94), "13"),
        # The case study in the plane (issue 21): 10,000 draws of an offset accident within 60 s on
        # 2 cores, and the 90 % intervals covering the truth of 200 synthetic offset accidents.
        Target("case_planar_10k_s", "bench", "<=", 60.0, "21", fmt="g", unit="s"),
        Target("case_planar_coverage_90", "case", "in", (0.86, 0.94), "21"),
    )
}
"""Every target, by the key of the measure it judges."""

CAMPAIGN_RUNS = 200
"""Blind runs of the full campaign (notebook 08's report run, the benchmark)."""
CAMPAIGN_LARGE_RUNS = 24
"""Runs of the campaign at a larger design (notebook 08's report run)."""
MISSPECIFIED_NULL_RUNS = 12
MISSPECIFIED_MENU_RUNS = 8
"""Null and menu-effect runs per wrong nuisance model (notebook 08's report run)."""
SBC_RUNS = 60
"""Runs of simulation-based calibration, every truth from the analysis' priors (notebook 08's report run)."""
CONTAMINATED_NULL_RUNS = 8
CONTAMINATED_MENU_RUNS = 10
"""Null and menu-effect runs with one gross recording error, each paired with its clean twin (notebook 08's
report run)."""
ORACLE_TABLES = 100
"""Null tables the semi-oracle's threshold is set on (notebook 08's report run)."""


def of_scope(scope):
    """The targets of one scope (``campaign``, ``misspecified``, ``bench`` or ``case``), by key."""
    return {k: t for k, t in TARGETS.items() if t.scope == scope}
