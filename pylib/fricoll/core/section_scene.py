"""The cross-section keys of a scene: which combinations are allowed, their defaults, and the
wetted polygon they describe.

A scene is a cross-section when ``[channel]`` has ``width`` (rectangles, trapezoids) or
``section`` (``shape = "surveyed"``); without either it is the infinitely wide plane, and every
section key is rejected (so a 1-D scene stays exactly as it was). Called by
:func:`fricoll.core.scene.parse_scene` on the type-checked raw values; the messages follow the
loader's form: file, key, value, allowed range, reason.
"""

from __future__ import annotations

import math
from typing import Any

from fricoll.core.section_geometry import (
    WettedSection,
    rectangle,
    rectangle_problems,
    surveyed,
    surveyed_problems,
    trapezoid,
    trapezoid_problems,
)

_SECTION_CHANNEL_KEYS = ("sidewall", "wall_friction", "shape", "bank_angle")
_BLOCK_MESH_KEYS = ("cells_across", "cells_depth", "grading_across", "grading_depth")
_GMSH_MESH_KEYS = ("cells_depth", "bed_cell_ratio")
#: below this bank angle a trapezoid is meshed by gmsh, not by the single blockMesh block,
#: whose faces next to the bank are non-orthogonal by 90 - angle degrees (docs/model.md §11)
BLOCK_MESH_MIN_BANK_ANGLE = 45.0
#: [solver] discharge_tolerance of a cross-section (docs/model.md section 11, "Convergence")
SECTION_DISCHARGE_TOLERANCE = 1e-8
#: [solver] secant_blend of a cross-section: 0.02 left the rough flume oscillating and 0.1 a
#: W/h = 4 flume with 80 cells across; 0.2 and 0.3 converged every section tried (docs/model.md
#: section 11); 0.3 keeps a margin
SECTION_SECANT_BLEND = 0.3
#: [solver] tolerance (largest final Ux residual) of a cross-section
SECTION_RESIDUAL_TOLERANCE = 1e-7
#: ... and of a bingham cross-section (the plug's residual lags its discharge)
SECTION_BINGHAM_RESIDUAL_TOLERANCE = 1e-4


def _fmt(v: Any) -> str:
    return repr(v) if isinstance(v, str) else f"{v}"


def uses_gmsh(shape: str, bank_angle: float | None) -> bool:
    """True when the section is meshed by gmsh: surveyed, or a trapezoid with flat banks."""
    return shape == "surveyed" or (
        shape == "trapezoidal" and bank_angle is not None and bank_angle < BLOCK_MESH_MIN_BANK_ANGLE
    )


def check_section(values: dict[str, dict[str, Any]], source: str, problems: list[str]) -> None:
    """Append one message per problem of the section keys of ``values`` to ``problems``."""
    ch, mesh = values["channel"], values["mesh"]

    def bad(key: str, value: Any, allowed: str, reason: str) -> None:
        problems.append(f"{source}: {key} = {_fmt(value)}: allowed {allowed} ({reason})")

    is_section = "width" in ch or "section" in ch or ch.get("shape") == "surveyed"
    if not is_section:
        for key in _SECTION_CHANNEL_KEYS:
            if key in ch:
                bad(
                    f"[channel] {key}",
                    ch[key],
                    "only in a cross-section (give [channel] width, or shape = 'surveyed' "
                    "with section)",
                    "without width the channel is infinitely wide: no walls or banks",
                )
        for key in (*_BLOCK_MESH_KEYS, "bed_cell_ratio"):
            if key in mesh:
                bad(
                    f"[mesh] {key}",
                    mesh[key],
                    "only in a cross-section ([channel] width or section)",
                    "the 1-D column is meshed by [mesh] cells and grading",
                )
        return
    shape = ch.get("shape", "rectangular")
    depth = ch["depth"]
    if shape == "surveyed":
        if "section" not in ch:
            problems.append(
                f"{source}: [channel] section: missing (required for shape = 'surveyed': the "
                "bed and banks as [[z, y], ...] in m)"
            )
        if "width" in ch:
            bad(
                "[channel] width",
                ch["width"],
                "no width with shape = 'surveyed'",
                "a surveyed section's width follows from its points and the depth",
            )
        if "section" in ch:
            for p in surveyed_problems(ch["section"], depth):
                problems.append(f"{source}: [channel] {p}")
    else:
        if "section" in ch:
            bad(
                "[channel] section",
                "[...]",
                "only with shape = 'surveyed'",
                f"shape = {shape!r} is given by width"
                + (" and bank_angle" if shape == "trapezoidal" else ""),
            )
        if "width" not in ch:
            problems.append(
                f"{source}: [channel] width: missing (required for shape = {shape!r}, m)"
            )
    if shape == "trapezoidal":
        if "bank_angle" not in ch:
            problems.append(
                f"{source}: [channel] bank_angle: missing (required for shape = 'trapezoidal': "
                "degrees from the horizontal, (0, 90])"
            )
        elif "width" in ch:
            for p in trapezoid_problems(ch["width"], ch["bank_angle"], depth):
                problems.append(f"{source}: [channel] {p}")
    elif "bank_angle" in ch:
        bad(
            "[channel] bank_angle",
            ch["bank_angle"],
            "only with shape = 'trapezoidal'",
            "rectangles have vertical walls; a surveyed section's banks are its points",
        )
    if shape == "rectangular" and "width" in ch:
        for p in rectangle_problems(ch["width"], depth):
            problems.append(f"{source}: [channel] {p}")
    sidewall = ch.get("sidewall", "rough")
    if sidewall == "smooth" and "wall_friction" not in ch:
        problems.append(
            f"{source}: [channel] wall_friction: missing (required for sidewall = 'smooth': "
            "the Coulomb coefficient mu_w of the wall, >= 0)"
        )
    if sidewall != "smooth" and "wall_friction" in ch:
        bad(
            "[channel] wall_friction",
            ch["wall_friction"],
            "only with sidewall = 'smooth'",
            f"sidewall = {sidewall!r} is "
            + ("no slip" if sidewall == "rough" else "shear free")
            + ": no Coulomb sliding",
        )
    solver = values["solver"]
    if solver.get("linearization") == "picard" and solver.get("secant_blend", 0.0) > 0.0:
        bad(
            "[solver] secant_blend",
            solver["secant_blend"],
            "0 or no key with linearization = 'picard'",
            "it moves the newton tangent towards the secant; picard is the secant already",
        )
    initial = values["solver"].get("initial", "rest")
    if initial != "rest":
        bad(
            "[solver] initial",
            initial,
            "'rest' in a cross-section",
            "the 1-D theory's profile is not a velocity field of the section",
        )
    gmsh = uses_gmsh(shape, ch.get("bank_angle"))
    wrong = (
        [k for k in mesh if k in _BLOCK_MESH_KEYS and k not in _GMSH_MESH_KEYS]
        if gmsh
        else ([k for k in mesh if k == "bed_cell_ratio"])
    )
    for key in wrong:
        bad(
            f"[mesh] {key}",
            mesh[key],
            ", ".join(f"[mesh] {k}" for k in (_GMSH_MESH_KEYS if gmsh else _BLOCK_MESH_KEYS)),
            "this section is meshed by "
            + (
                "gmsh (triangles and quadrilaterals of size depth/cells_depth)"
                if gmsh
                else "blockMesh (one graded block)"
            ),
        )


def section_defaults(values: dict[str, dict[str, Any]]) -> list[tuple[str, str, Any]]:
    """``(table, key, value)`` for every section key a section scene leaves out."""
    from fricoll.core.scene import SECTION_MESH_DEFAULTS

    ch, mesh = values["channel"], values["mesh"]
    if "width" not in ch and "section" not in ch:
        return []
    out: list[tuple[str, str, Any]] = []
    for key, default in (("shape", "rectangular"), ("sidewall", "rough")):
        if key not in ch:
            out.append(("channel", key, default))
    if "discharge_tolerance" not in values["solver"]:
        # the secant iteration converges linearly (about 0.95 per iteration on the flumes):
        # a discharge steady to 1e-8 per iteration is within about 2e-7 of the limit
        out.append(("solver", "discharge_tolerance", SECTION_DISCHARGE_TOLERANCE))
    if "tolerance" not in values["solver"]:
        # the last Ux residual follows the last change: about 0.5 x the discharge change; a
        # bingham plug settles after its discharge (2e-7 ... 7e-6 when q is steady to 1e-8,
        # docs/stability.md)
        bingham = values["model"].get("closure") == "bingham"
        out.append(
            (
                "solver",
                "tolerance",
                SECTION_BINGHAM_RESIDUAL_TOLERANCE if bingham else SECTION_RESIDUAL_TOLERANCE,
            )
        )
    if (
        "secant_blend" not in values["solver"]
        and values["solver"].get("linearization", "newton") == "newton"
    ):
        # the pure tangent iteration does not contract in 2-D (docs/model.md section 11)
        out.append(("solver", "secant_blend", SECTION_SECANT_BLEND))
    shape = ch.get("shape", "rectangular")
    keys = _GMSH_MESH_KEYS if uses_gmsh(shape, ch.get("bank_angle")) else _BLOCK_MESH_KEYS
    for key in keys:
        if key not in mesh:
            out.append(("mesh", key, SECTION_MESH_DEFAULTS[key]))
    return out


def wetted_section(channel: Any) -> WettedSection:
    """The wetted polygon of a section scene's ``[channel]`` (a validated Channel)."""
    if channel.shape == "surveyed":
        return surveyed(channel.section, channel.depth)
    if channel.shape == "trapezoidal":
        return trapezoid(channel.width, channel.bank_angle, channel.depth)
    return rectangle(channel.width, channel.depth)


def gmsh_cell_sizes(depth: float, cells_depth: int, bed_cell_ratio: float) -> tuple[float, float]:
    """(interior, bed) element sizes [m] of a gmsh-meshed section."""
    size = depth / cells_depth
    return size, max(size * bed_cell_ratio, math.ulp(size))
