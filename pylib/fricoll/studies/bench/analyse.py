"""Observed orders, overhead ratios, the targets and the recommended default mesh."""

from __future__ import annotations

import itertools
import math
from typing import Any

from fricoll.studies.bench.plan import (
    DEFAULT_U_SOLVER,
    RECOMMEND_DISCHARGE,
    RECOMMEND_INTERIOR_MAX,
    TARGET_DISCHARGE,
    TARGET_ITERATIONS,
    TARGET_ORDER,
    TARGET_WALL_S,
    Bench,
)

# --- analysis --------------------------------------------------------------------------------


def observed_orders(cells: list[int], errors: list[float]) -> dict[str, Any]:
    """Pairwise orders log(e_k/e_k+1)/log(N_k+1/N_k), the finest pair's, and a fit of the last
    three points."""
    pts = sorted(
        (n, abs(e)) for n, e in zip(cells, errors, strict=True) if e is not None and e == e
    )
    pairs = []
    for (n0, e0), (n1, e1) in itertools.pairwise(pts):
        pairs.append(math.log(e0 / e1) / math.log(n1 / n0) if e0 > 0 and e1 > 0 else math.nan)
    fit = math.nan
    last = [(n, e) for n, e in pts[-3:] if e > 0]
    if len(last) >= 2:
        xs = [math.log(n) for n, _ in last]
        ys = [math.log(e) for _, e in last]
        mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
        fit = -sum((x - mx) * (y - my) for x, y in zip(xs, ys, strict=True)) / sum(
            (x - mx) ** 2 for x in xs
        )
    return {
        "cells": [n for n, _ in pts],
        "errors": [e for _, e in pts],
        "pairwise": pairs,
        "finest_pair": pairs[-1] if pairs else math.nan,
        "fit_last3": fit,
    }


ORDER_METRICS = (
    "profile_l2_rel_error_interior_viscous",
    "profile_max_rel_error_interior_viscous",
    "discharge_rel_error_viscous",
    "profile_l2_rel_error_interior",
    "profile_max_rel_error_interior",
    "discharge_rel_error",
)


def analyse_orders(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Observed orders of every refinement series with default settings, keyed
    ``"scene|method|grading=g"`` (OpenFOAM and the direct Newton solve from rest)."""
    import pandas as pd

    kept = [
        r
        for r in rows
        if r["series"] == "refinement"
        and (
            (r["method"] == "direct" and (r["linearization"], r["initial"]) == ("newton", "rest"))
            or (r["method"] == "openfoam" and r["converged"] and _default_settings(r))
        )
    ]
    if not kept:
        return {}
    table = pd.DataFrame(kept).reindex(
        columns=["scene", "method", "grading", "cells", *ORDER_METRICS]
    )
    result = {}
    for (scene, method, grading), rs in table.groupby(
        ["scene", "method", "grading"], sort=False, dropna=False
    ):
        if rs["cells"].nunique() < 2:
            continue
        cells = [int(n) for n in rs["cells"]]
        result[f"{scene}|{method}|grading={grading:g}"] = {
            m: observed_orders(cells, [float(e) for e in rs[m]]) for m in ORDER_METRICS
        }
    return result


def _default_settings(r: dict[str, Any]) -> bool:
    return (
        r["linearization"] == "newton"
        and r["relaxation"] == 1.0
        and r["initial"] == "rest"
        and r["linear_solver"] == DEFAULT_U_SOLVER
    )


def _find(rows, **kw) -> list[dict[str, Any]]:
    return [r for r in rows if all(r.get(k) == v for k, v in kw.items())]


def analyse(bench: Bench, default_name: str, mesh_default: tuple[int, float]) -> None:
    """Orders, overhead ratios, targets and the recommended default mesh into ``bench.info``."""
    rows = bench.rows
    info = bench.info
    info["observed_orders"] = analyse_orders(rows)
    n0, g0 = mesh_default
    # overhead of OpenFOAM against the in-process limit, default scene and mesh
    ofr = [
        r
        for r in _find(rows, scene=default_name, method="openfoam", cells=n0, grading=g0)
        if r["converged"] and _default_settings(r)
    ]
    direct = {
        (r["linearization"], r["initial"]): r
        for r in _find(rows, scene=default_name, method="direct", cells=n0, grading=g0)
    }
    ana = _find(rows, scene=default_name, method="analytic", cells=n0, grading=g0)
    bd = info.get("breakdown", {})
    cli = bd.get("fricoll_run", {}).get(
        "total_wall_time_s", ofr[0]["total_wall_time_s"] if ofr else math.nan
    )
    if ofr and direct:
        newton = direct[("newton", "rest")]["solver_wall_time_s"]
        inv = direct[("flux-inversion", "")]["solver_wall_time_s"]
        info["overhead"] = {
            "mesh": {"cells": n0, "grading": g0},
            "fricoll_run_total_s": cli,
            "simpleFoam_s": ofr[0]["solver_wall_time_s"],
            "direct_newton_from_rest_s": newton,
            "direct_newton_from_theory_s": direct[("newton", "theory")]["solver_wall_time_s"],
            "direct_flux_inversion_s": inv,
            "analytic_evaluation_s": ana[0]["solver_wall_time_s"] if ana else math.nan,
            "ratio_fricoll_run_to_direct_newton": cli / newton,
            "ratio_simpleFoam_to_direct_newton": ofr[0]["solver_wall_time_s"] / newton,
            "ratio_fricoll_run_to_flux_inversion": cli / inv,
            "ratio_fricoll_run_to_analytic": cli / ana[0]["solver_wall_time_s"]
            if ana
            else math.nan,
            "iterations_openfoam": ofr[0]["iterations"],
            "iterations_direct_newton_from_rest": direct[("newton", "rest")]["iterations"],
        }
    # targets
    targets: dict[str, Any] = {}
    if ofr:
        r = ofr[0]
        targets["wall_time"] = {
            "target_s": TARGET_WALL_S,
            "measured_s": cli,
            "met": cli <= TARGET_WALL_S,
        }
        vis = [
            x
            for x in rows
            if x["scene"] == default_name and x["method"] == "analytic" and x.get("cells") == n0
        ]
        floor = vis[0]["discharge_rel_error_viscous"] if vis else math.nan
        best = min(
            (
                x
                for x in rows
                if x["scene"] == default_name and x["method"] == "openfoam" and x["converged"]
            ),
            key=lambda x: abs(x["discharge_rel_error"]),
        )
        targets["discharge"] = {
            "target_rel": TARGET_DISCHARGE,
            "measured_rel_at_default_mesh": r["discharge_rel_error"],
            "best_rel": best["discharge_rel_error"],
            "best_at": {"cells": best["cells"], "grading": best["grading"]},
            "model_difference_rel": -floor / (1.0 + floor) if floor == floor else math.nan,
            "discretisation_error_rel_at_default_mesh": r["discharge_rel_error_viscous"],
            "met": abs(r["discharge_rel_error"]) <= TARGET_DISCHARGE,
            "met_against_viscous_reference": abs(r["discharge_rel_error_viscous"])
            <= TARGET_DISCHARGE,
        }
    from_rest = [
        x
        for x in rows
        if x["scene"] == default_name
        and x["method"] == "openfoam"
        and x["initial"] == "rest"
        and x["converged"]
        and x["linearization"] == "newton"
        and x["relaxation"] == 1.0
        and x["linear_solver"] == DEFAULT_U_SOLVER
    ]
    if from_rest:
        worst = max(from_rest, key=lambda x: x["iterations"])
        targets["iterations"] = {
            "target": TARGET_ITERATIONS,
            "max_from_rest_default_settings": worst["iterations"],
            "at": {"cells": worst["cells"], "grading": worst["grading"]},
            "at_default_mesh": ofr[0]["iterations"] if ofr else None,
            "met": worst["iterations"] <= TARGET_ITERATIONS,
        }
    key = f"{default_name}|openfoam|grading=1"
    if key in info["observed_orders"]:
        o = info["observed_orders"][key]["profile_l2_rel_error_interior_viscous"]
        targets["order"] = {
            "target": TARGET_ORDER,
            "metric": "interior L2 error against the viscous reference, uniform refinement",
            "observed_finest_pair": o["finest_pair"],
            "observed_fit_last3": o["fit_last3"],
            "met": o["finest_pair"] >= TARGET_ORDER,
        }
    info["targets"] = targets
    # recommendation: a mesh (cells, grading) of the refinement series, judged on every scene
    info["recommendation"] = recommend(rows, default_name)
    rec = info["recommendation"]
    for m in bd.get("mesh_comparison", []):
        if (m["cells"], m["grading"]) == (rec.get("cells"), rec.get("grading")):
            rec["fricoll_run_total_s_alternating"] = m["total_wall_time_s"]
        if (m["cells"], m["grading"]) == mesh_default:
            rec["default_mesh_fricoll_run_total_s_alternating"] = m["total_wall_time_s"]


def recommend(rows: list[dict[str, Any]], default_name: str) -> dict[str, Any]:
    """The fewest cells (then the smallest worst discharge error) such that on every scene of
    the refinement series the run converged, the discretisation error of the discharge (against
    the viscous reference) is at most RECOMMEND_DISCHARGE, the interior cells are within
    RECOMMEND_INTERIOR_MAX of the reference, and `fricoll run` of the default scene took at
    most TARGET_WALL_S. Cells, not the measured wall time, break ties: up to 1280 cells the wall
    time is flat within its run-to-run noise."""
    ref = [
        x
        for x in rows
        if x["method"] == "openfoam" and x["series"] == "refinement" and _default_settings(x)
    ]
    scenes = {x["scene"] for x in ref}
    table = []
    for mesh in sorted({(x["cells"], x["grading"]) for x in ref}):
        rs = [x for x in ref if (x["cells"], x["grading"]) == mesh]
        if {x["scene"] for x in rs} != scenes:
            continue
        ok = all(x["converged"] for x in rs)
        worst_q = max(abs(x["discharge_rel_error_viscous"]) for x in rs) if ok else math.inf
        worst_i = max(x["profile_max_rel_error_interior_viscous"] for x in rs) if ok else math.inf
        t = [x["total_wall_time_s"] for x in rs if x["scene"] == default_name]
        table.append(
            {
                "cells": mesh[0],
                "grading": mesh[1],
                "worst_discharge_rel_error_viscous": worst_q,
                "worst_profile_max_rel_error_interior_viscous": worst_i,
                "default_scene_total_wall_time_s": t[0] if t else math.nan,
                "meets": ok
                and worst_q <= RECOMMEND_DISCHARGE
                and worst_i <= RECOMMEND_INTERIOR_MAX
                and (not t or t[0] <= TARGET_WALL_S),
            }
        )
    rule = (
        f"fewest cells such that on every scene ({', '.join(sorted(scenes))}) the run "
        f"converged, |discharge error vs viscous reference| <= {RECOMMEND_DISCHARGE:g}, interior "
        f"max error vs viscous reference <= {RECOMMEND_INTERIOR_MAX:g}, and `fricoll run` of "
        f"the default scene <= {TARGET_WALL_S:g} s; ties: smallest worst discharge error"
    )
    cands = [t for t in table if t["meets"]]
    if not cands:
        return {"rule": rule, "note": "no mesh met the rule", "table": table}
    best = min(cands, key=lambda t: (t["cells"], t["worst_discharge_rel_error_viscous"]))
    return {"rule": rule, **best, "table": table}
