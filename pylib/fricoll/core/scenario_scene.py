"""The ``[scenario]`` table of a scene: a transient free-surface flow (interFoam) instead of a
steady run (docs/scenes.md, "Scenarios"; docs/model.md section 13).

``kind`` selects it:

``uniform``   the uniform channel with a real free surface: a periodic inclined box, the
              suspension ([channel] depth deep) under ``air_height`` of air, released from rest;
              it must settle to the steady solution of the analytic core
``collapse``  granular column collapse: a column ``column_length`` x ``column_height`` released
              on a horizontal rough bed ([channel] slope = 0), spreading and stopping

A scene without ``[scenario]`` is a steady run exactly as before: no scenario key appears in
it, its case or its ``scene.toml``. Called by :func:`fricoll.core.scene.parse_scene` on the
type-checked raw values; messages follow the loader's form (key, value, allowed, reason).
"""

from __future__ import annotations

import math
from typing import Any

SCENARIO_KINDS = ("uniform", "collapse")
#: keys each kind takes besides the common ones
KIND_KEYS = {
    "uniform": ("air_height", "cells_depth"),
    "collapse": ("column_length", "column_height", "domain_length", "cell_size"),
}
COMMON_KEYS = ("kind", "end_time", "max_courant", "write_interval", "pressure_floor")
#: interFoam's Courant limit for the momentum and the interface (its tutorials use 0.5-1)
DEFAULT_MAX_COURANT = 0.5
#: frames of the animation (write times) when ``write_interval`` is not given
DEFAULT_FRAMES = 40
#: uniform: cells across the suspension's depth, and the air layer's height over the depth
UNIFORM_CELLS_DEPTH = 40
UNIFORM_AIR_RATIO = 0.5
#: collapse: cells over the column's height, the domain's length over the runout law's reach
COLLAPSE_CELLS_HEIGHT = 40
COLLAPSE_DOMAIN_MARGIN = 1.5
#: effective-normal-stress floor relative to the column's bed pressure rho' g H (regularises
#: mu(I) and the Coulomb part where the pressure vanishes: the surface, the front)
PRESSURE_FLOOR_RATIO = 1e-4


def _fmt(v: Any) -> str:
    return repr(v) if isinstance(v, str) else f"{v}"


def lajeunesse_runout(a: float) -> float:
    """Runout over the initial length, (L_f - L0)/L0, of Lajeunesse, Monnier & Homsy (2005):
    1.2 a for a <= 2.3 and 1.9 a^(2/3) above (a = H0/L0)."""
    return 1.2 * a if a <= 2.3 else 1.9 * a ** (2.0 / 3.0)


def lajeunesse_height(a: float) -> float:
    """Final height over the initial length, H_f/L0 (ibid.): a for a <= 0.7, a^(1/3) above."""
    return a if a <= 0.7 else a ** (1.0 / 3.0)


def check_scenario(values: dict[str, dict[str, Any]], source: str, problems: list[str]) -> None:
    """Append one message per problem of the ``[scenario]`` keys of ``values``."""
    sc, ch = values.get("scenario", {}), values["channel"]
    if not sc:
        return

    def bad(key: str, value: Any, allowed: str, reason: str) -> None:
        problems.append(f"{source}: {key} = {_fmt(value)}: allowed {allowed} ({reason})")

    kind = sc.get("kind")
    if kind is None:
        for key, value in sc.items():
            bad(
                f"[scenario] {key}",
                value,
                f"only with [scenario] kind = {' or '.join(map(repr, SCENARIO_KINDS))}",
                "[scenario] kind: missing (required with a [scenario] table)",
            )
        return
    allowed = set(COMMON_KEYS) | set(KIND_KEYS[kind])
    for key in sc:
        if key not in allowed:
            others = [k for k, keys in KIND_KEYS.items() if key in keys]
            bad(
                f"[scenario] {key}",
                sc[key],
                f"only with kind = {others[0]!r}" if others else "a key of [scenario]",
                f"kind = {kind!r} takes {', '.join(sorted(allowed - {'kind'}))}",
            )
    for key in ("width", "section", "sidewall", "wall_friction", "shape", "bank_angle"):
        if key in ch:
            bad(
                f"[channel] {key}",
                ch[key],
                "no cross-section keys in a scenario",
                f"a {kind} scenario is a long-section (x along the bed, y normal to it), "
                "infinitely wide",
            )
    if kind == "collapse":
        slope = ch.get("slope", 0.0)
        if slope != 0.0:
            bad(
                "[channel] slope",
                slope,
                "0 for kind = 'collapse'",
                "the column collapses on a horizontal bed (Lajeunesse et al. 2005, Lagrée et "
                "al. 2011); an inclined collapse has no steady deposit law to check against",
            )
        for key in ("column_length", "column_height"):
            if key not in sc:
                problems.append(f"{source}: [scenario] {key}: missing (required, m)")
        length, height = sc.get("column_length"), sc.get("column_height")
        if length and height:
            a = height / length
            if not 0.1 <= a <= 20:
                bad(
                    "[scenario] column_height",
                    height,
                    f"[{0.1 * length:g}, {20 * length:g}] m (aspect ratio 0.1 to 20)",
                    f"a = H0/L0 = {a:.3g}; the runout laws are measured for a = 0.5 to 20",
                )
            reach = length * (1 + lajeunesse_runout(a))
            dom = sc.get("domain_length")
            if dom is not None and dom < reach:
                bad(
                    "[scenario] domain_length",
                    dom,
                    f">= {reach:.4g} m",
                    "the deposit must fit: L0 (1 + runout law) by Lajeunesse et al. 2005",
                )


def scenario_defaults(values: dict[str, dict[str, Any]]) -> list[tuple[str, str, Any]]:
    """(table, key, value) of the defaults a scenario's kind implies, for the keys not given."""
    sc, ch = values.get("scenario", {}), values["channel"]
    if not sc:
        return []
    out: list[tuple[str, str, Any]] = []

    def default(key: str, value: Any) -> None:
        if key not in sc:
            out.append(("scenario", key, value))

    kind = sc["kind"]
    default("max_courant", DEFAULT_MAX_COURANT)
    if kind == "uniform":
        h = ch["depth"]
        default("air_height", UNIFORM_AIR_RATIO * h)
        default("cells_depth", UNIFORM_CELLS_DEPTH)
    else:
        length, height = sc["column_length"], sc["column_height"]
        if "depth" not in ch:  # the scale of the regularisation: the column's height
            out.append(("channel", "depth", height))
        a = height / length
        reach = length * (1 + lajeunesse_runout(a))
        default("domain_length", _round(COLLAPSE_DOMAIN_MARGIN * reach))
        default("cell_size", _round(height / COLLAPSE_CELLS_HEIGHT))
    return out


def _round(x: float) -> float:
    """``x`` to 3 significant digits (a default a user can read and type)."""
    return float(f"{x:.3g}") if x > 0 and math.isfinite(x) else x
