"""``fricoll stress``: a sweep that tries to break the OpenFOAM solver, reported as a table.

Axes (issue "stress"): slopes 0.25 deg and 1 deg above theta1, mid-window, 1 deg and 0.25 deg
below theta2; h/R from 20 to 20 000; a dry (air) and a water-saturated material; extreme but
valid A and C; 20 to 1280 cells; no grading and strong grading; regularization and viscosity
cap x0.1, x1, x10; initial field from rest, from the theory and from twice the theory.

The full factorial is far too big, so the sweep is made of *points* (every parameter but the
initial field and the regularization) in groups:

``factorial``  material x slope x h/R, the hardest axes, at the default numerics;
``model``      extreme A and C (each slope of the window that is valid), h/R = 200;
``mesh``       cells 20 ... 1280 x grading (none, default, strong, extreme), mid-window;
``cap``        viscosity cap x0.1, x1, x10 (mid-window);
``picard``     the secant linearization (mid-window);
``corners``    cells x grading x h/R x window edges, each at its extremes;
``edge``       beyond the issue's axes: slopes 0.01 to 1e-8 deg above theta1 and at theta2
               exactly (the window is closed there), on three meshes;
``controls``   configurations that cannot converge, each expected to fail with its documented
               cause (iteration limit, divergence, residual not reached, wall-clock timeout,
               invalid scene).

Every point is run from the three initial fields at x0.1, x1 and x10 the default
regularization (``RUNS_PER_POINT`` = 9 runs), so each point gives the spread of the discharge
across initial fields and its change for a 10x change of the regularization. Outputs in
``--out``: ``stress.csv`` (one row per run), ``stress.md`` (tables and the target checks),
``runs/<id>/`` the cases of the failed runs (successful ones are deleted unless ``--keep``).

Modules: :mod:`.plan` the axes, specs and controls, :mod:`.measure` one run, :mod:`.analyse`
the per-point quantities and target checks, :mod:`.report` stress.csv and stress.md,
:mod:`.command` the sweep and its sub-command. The reference with the fluid viscosity is
:func:`fricoll.solvers.direct.viscous_reference`.
"""

from __future__ import annotations

from fricoll.studies.stress.analyse import POINT_KEYS, checks, derive, targets_met
from fricoll.studies.stress.command import cmd_stress, register, sweep
from fricoll.studies.stress.measure import run_one
from fricoll.studies.stress.plan import (
    COLUMNS,
    CONTROLS,
    DEFAULT_TIMEOUT_S,
    INITIAL_SPREAD_TOL,
    MATERIALS,
    REGULARIZATION_TOL,
    RUNS_PER_POINT,
    Spec,
    base_scene,
    build_scene,
    plan,
    slope_of,
    window,
)
from fricoll.studies.stress.report import machine, report, write_csv

__all__ = [
    "COLUMNS",
    "CONTROLS",
    "DEFAULT_TIMEOUT_S",
    "INITIAL_SPREAD_TOL",
    "MATERIALS",
    "POINT_KEYS",
    "REGULARIZATION_TOL",
    "RUNS_PER_POINT",
    "Spec",
    "base_scene",
    "build_scene",
    "checks",
    "cmd_stress",
    "derive",
    "machine",
    "plan",
    "register",
    "report",
    "run_one",
    "slope_of",
    "sweep",
    "targets_met",
    "window",
    "write_csv",
]
