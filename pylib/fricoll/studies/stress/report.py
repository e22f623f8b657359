"""stress.csv (pandas) and stress.md (tables per axis, target checks, failures, controls)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from fricoll.base.jsonout import machine_info
from fricoll.post.text import fmt as _fmt
from fricoll.studies.stress.analyse import (
    BEYOND_GROUPS,
    checks,
    finite_absmax,
    finite_max,
    num,
    targets_met,
)
from fricoll.studies.stress.plan import COLUMNS, INITIAL_SPREAD_TOL, REGULARIZATION_TOL


def write_csv(rows: list[dict[str, Any]], path: Path) -> None:
    """stress.csv: one row per run, the columns of COLUMNS (missing values empty). Values keep
    their Python type, so floats are written as their shortest round-trip repr."""
    import pandas as pd

    table = pd.DataFrame(
        {c: pd.Series([r.get(c, "") for r in rows], dtype=object) for c in COLUMNS}
    )
    table.to_csv(path, index=False, na_rep="")


def _cell(v: Any) -> Any:
    """A value in a markdown table: floats to 10 significant digits, the rest as they are."""
    return _fmt(v, ".10g") if isinstance(v, float) else v


AXES = (
    ("group", "group"),
    ("material", "material"),
    ("slope", "slope"),
    ("h_over_R", "h/R"),
    ("A", "A"),
    ("C", "C"),
    ("cells", "cells"),
    ("grading", "grading"),
    ("regularization", "regularization"),
    ("viscosity_cap", "viscosity cap (x bed viscosity)"),
    ("initial", "initial field"),
    ("linearization", "linearization"),
)


def _rel(v: float) -> str:
    return _fmt(100 * v, "+.3f") + " %" if math.isfinite(v) else "-"


TABLE_HEAD = (
    "| runs | converged | failed | max iterations | max q spread (init) "
    "| max abs q change (reg x10) | q error vs (31) | q error vs viscous | max interior "
    "profile error |"
)


def _stats(sel: list[dict[str, Any]]) -> str:
    conv = [r for r in sel if r["outcome"] == "converged"]
    return (
        f"| {len(sel)} | {len(conv)} | {len(sel) - len(conv)} "
        f"| {_fmt(finite_max([num(r['iterations']) for r in conv]), '.0f')} "
        f"| {_fmt(finite_max([num(r['q_spread_initial']) for r in conv]))} "
        f"| {_fmt(finite_max([abs(num(r['q_change_reg_x10'])) for r in conv]))} "
        f"| {_rel(finite_absmax([num(r['discharge_rel_error']) for r in conv]))} "
        f"| {_rel(finite_absmax([num(r['discharge_rel_error_viscous']) for r in conv]))} "
        f"| {_rel(finite_max([num(r['profile_max_rel_error_interior']) for r in conv]))} |"
    )


def _target_table(c: dict[str, Any]) -> list[str]:
    def verdict(bad: bool) -> str:
        return "FAIL" if bad else "pass"

    return [
        "| check | target | measured | |",
        "|---|---|---|---|",
        f"| valid runs converged | all | {c['converged']} / {c['valid']} "
        f"| {verdict(c['not_converged'] > 0)} |",
        f"| NaN / divergence | 0 | {c['nan']} | {verdict(c['nan'] > 0)} |",
        f"| iteration limit reached | 0 | {c['iteration_limit']} "
        f"| {verdict(c['iteration_limit'] > 0)} |",
        f"| wall-clock timeouts (hangs) | 0 | {c['timeouts']} | {verdict(c['timeouts'] > 0)} |",
        f"| q spread across initial fields | <= {INITIAL_SPREAD_TOL:g} "
        f"| max {_fmt(c['max_q_spread_initial'])} ({c['spread_over_tol']} over) "
        f"| {verdict(c['spread_over_tol'] > 0)} |",
        f"| q change for 10x regularization | <= {REGULARIZATION_TOL:g} "
        f"| max {_fmt(c['max_q_change_reg_x10'])} ({c['reg_over_tol']} over) "
        f"| {verdict(c['reg_over_tol'] > 0)} |",
        f"| impossible configurations fail with the documented cause | all "
        f"| {c['controls_as_expected']} / {c['controls']} "
        f"| {verdict(c['controls_as_expected'] != c['controls'])} |",
    ]


def report(rows: list[dict[str, Any]], meta: dict[str, Any]) -> str:
    """Markdown: the target checks, a table per axis, the edge group, failures, controls."""
    c = checks(rows)
    lines = [
        "# fricoll stress: stability sweep",
        "",
        f"Command: `{meta['command']}`  ",
        f"Machine: {meta['machine']}  ",
        f"Total wall time: {meta['wall_time_s']:.0f} s for {len(rows)} runs "
        f"(per-run timeout {meta['timeout_s']:g} s).",
        "",
        "## Target checks (the issue's axes)",
        "",
        *_target_table(c),
        "",
        f"Invalid combinations skipped (scene validation refuses them, e.g. a slope outside a "
        f"narrow window; one CSV row each): {c['invalid_skipped']}. Largest iteration count of "
        f"a converged run: {_fmt(c['max_iterations'], '.0f')}; slowest run "
        f"{_fmt(c['max_wall_time_s'], '.2f')} s.",
        "",
        f"**Overall: {'all targets met' if targets_met(c) else 'targets NOT met'}.**",
        "",
        "## Per axis",
        "",
        "Valid runs of the issue's axes (controls and the edge group excluded). Errors against "
        "(31) are signed, the largest in magnitude; `vs viscous` compares with the same local "
        "law including the fluid viscosity, which (31) neglects.",
        "",
        "| axis | value " + TABLE_HEAD,
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    valid = [
        r
        for r in rows
        if not r["control"] and r["outcome"] != "invalid" and r["group"] not in BEYOND_GROUPS
    ]
    for key, label in AXES:
        values: list[Any] = []
        for r in valid:
            if r[key] not in values:
                values.append(r[key])
        if key in ("h_over_R", "A", "C", "cells", "grading", "regularization", "viscosity_cap"):
            values.sort(key=float)
        for v in values:
            lines.append(f"| {label} | {_cell(v)} " + _stats([r for r in valid if r[key] == v]))
    edge = [r for r in rows if r["group"] in BEYOND_GROUPS and r["outcome"] != "invalid"]
    if edge:
        ce = checks(rows, beyond=True)
        lines += [
            "",
            "## Beyond the issue's axes: the window's very ends",
            "",
            "Slopes 0.01 to 1e-8 deg above theta1 (E = tan(theta)/tan(theta1) - 1 is the "
            "relative excess of the driving stress over the yield stress) and exactly at "
            "theta2, each on three meshes, every initial field and regularization. Not part of "
            "the targets above; the same checks:",
            "",
            *_target_table(ce),
            "",
            "| material | slope | E " + TABLE_HEAD,
            "|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        keys: list[tuple[str, str]] = []
        for r in edge:
            if (r["material"], r["slope"]) not in keys:
                keys.append((r["material"], r["slope"]))
        for mat, sl in keys:
            sel = [r for r in edge if r["material"] == mat and r["slope"] == sl]
            lines.append(
                f"| {mat} | {sl} | {_fmt(num(sel[0]['yield_excess']), '.2e')} " + _stats(sel)
            )
    failed = [r for r in rows if not r["control"] and r["outcome"] not in ("converged", "invalid")]
    lines += ["", "## Valid runs that did not converge", ""]
    if not failed:
        lines.append("None.")
    else:
        lines += [
            "| id | group | material | slope | h/R | A | C | cells | grading | reg | cap | initial "
            "| iterations | cause |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for r in failed:
            lines.append(
                f"| {r['id']} | {r['group']} | {r['material']} | {r['slope']} "
                f"| {_cell(r['h_over_R'])} | {_cell(r['A'])} | {_cell(r['C'])} | {r['cells']} "
                f"| {_cell(r['grading'])} | {_cell(r['regularization'])} "
                f"| {_cell(r['viscosity_cap'])} | {r['initial']} | {r['iterations']} "
                f"| {_md(r['cause'])} |"
            )
    lines += [
        "",
        "## Impossible configurations (controls)",
        "",
        "| control | expected cause | outcome | iterations | wall time [s] | cause |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        if r["control"]:
            lines.append(
                f"| {r['control']} | `{r['expected']}` | "
                f"{'as expected' if r['as_expected'] is True else 'UNEXPECTED: ' + r['outcome']} "
                f"| {r['iterations']} | {_fmt(num(r['wall_time_s']), '.2f')} | {_md(r['cause'])} |"
            )
    return "\n".join(lines) + "\n"


def _md(text: Any) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")[:300]


# --- command ------------------------------------------------------------------------------------


def machine() -> str:
    """One line describing the machine (for stress.md)."""
    m = machine_info()
    return (
        f"{m['cpu_model']}, {m['nproc']} cores, run on core(s) "
        f"{','.join(map(str, m['cpu_affinity']))}; {m['os']}, Linux {m['kernel']}, "
        f"Python {m['python']}"
    )
