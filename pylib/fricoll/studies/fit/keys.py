"""Which scene constants a fit may adjust, and the range each may take.

Every fitted constant is positive and is fitted as its logarithm, inside bounds: the scene's
own allowed range (docs/scenes.md) narrowed by the steady window of every slope in the data, so
that no trial value of the least squares leaves the regime the forward model describes (eq 33
for the frictional-collisional closure: tan(theta) > k rho'/rho; mu(I): mu_s < rho tan(theta)/rho'
< mu_2; bingham: tau_y below the bed shear stress rho g sin(theta) h).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from fricoll.core.scene import TABLES, Scene
from fricoll.studies.fit.data import FitData

#: the constants of each closure that a fit may adjust, and what they do there
CLOSURE_KEYS: dict[str, dict[str, str]] = {
    "frictional-collisional": {
        "model.A": "the velocity scale V = A sqrt(g R cos(theta)(tan(theta) - k rho'/rho)) (30)",
        "model.C": "the granular pressure (32) and theta2 (33) only, not the velocity",
        "model.friction_coefficient": "k: V and theta1 (33)",
        "material.friction_angle": "k = tan(friction_angle) when [model] friction_coefficient "
        "is not given",
    },
    "mu-i": {
        "model.mu_s": "mu(I) at I = 0",
        "model.mu_2": "mu(I) as I -> infinity",
        "model.I_0": "the inertial number of mu(I) midway between mu_s and mu_2",
    },
    "newtonian": {"model.viscosity": "eta: u = (G/eta)(h y - y^2/2)"},
    "bingham": {
        "model.yield_stress": "tau_y: the plug height h - tau_y/G",
        "model.viscosity": "eta: the sheared layer below the plug",
    },
}
#: the scene's allowed range of each key (docs/scenes.md), and its unit
SCENE_RANGE: dict[str, tuple[float, float, str]] = {
    "model.A": (0.01, 100.0, "-"),
    "model.C": (1e-4, 1e6, "-"),
    "model.friction_coefficient": (0.01, 100.0, "-"),
    "material.friction_angle": (1.0, 85.0, "deg"),
    "model.mu_s": (0.01, 10.0, "-"),
    "model.mu_2": (0.01, 10.0, "-"),
    "model.I_0": (1e-3, 10.0, "-"),
    "model.viscosity": (1e-7, 1e6, "Pa s"),
    "model.yield_stress": (0.0, math.inf, "Pa"),
}
#: trial values stay this far (relative) inside an open bound of the steady window
WINDOW_MARGIN = 1e-6


@dataclass(frozen=True)
class FitKey:
    """One constant to fit: its scene value (the start) and its bounds."""

    key: str  #: dotted scene key, e.g. ``model.A``
    start: float  #: the scene's value
    lower: float
    upper: float
    unit: str
    why_bounds: str  #: where the bounds come from

    def clip(self, v: float) -> float:
        """``v`` moved strictly inside the bounds (in log space, by 1e-3 of their span)."""
        lo, hi = math.log(self.lower), math.log(self.upper)
        pad = 1e-3 * (hi - lo)
        return math.exp(min(max(math.log(v), lo + pad), hi - pad))


def parse_keys(text: str) -> list[str]:
    """``model.A,model.C`` -> ``["model.A", "model.C"]`` (no repeats, none empty)."""
    keys = [k.strip() for k in text.split(",")]
    if not keys or any(not k for k in keys):
        raise ValueError(f"--fit {text!r}: allowed a comma-separated list of scene keys")
    dup = sorted({k for k in keys if keys.count(k) > 1})
    if dup:
        raise ValueError(f"--fit {text!r}: {dup[0]} given twice")
    return keys


def scene_value(scene: Scene, key: str) -> float | None:
    table, _, name = key.partition(".")
    return getattr(getattr(scene, table), name)  # type: ignore[no-any-return]


def _exists(scene: Scene, key: str) -> bool:
    table, dot, name = key.partition(".")
    if not dot or table not in TABLES:
        return False
    return name in {f.name for f in dataclasses.fields(getattr(scene, table))}


def resolve_keys(scene: Scene, keys: list[str], data: FitData) -> list[FitKey]:
    """The :class:`FitKey` of each key; ValueError for a key the scene's closure does not use."""
    closure = scene.model.closure
    allowed = CLOSURE_KEYS[closure]
    out = []
    for key in keys:
        if key not in allowed:
            if not _exists(scene, key):
                why = "no such scene key (docs/scenes.md lists them)"
            elif any(key in ks for ks in CLOSURE_KEYS.values()):
                users = [c for c, ks in CLOSURE_KEYS.items() if key in ks]
                why = (
                    f"a constant of the {' and '.join(users)} closure; the scene's [model] "
                    f"closure = {closure!r} does not use it"
                )
            else:
                why = "not a model constant: a measured condition of the flow, not fitted"
            raise ValueError(
                f"--fit {key}: allowed for closure {closure!r}: {', '.join(allowed)} ({why})"
            )
        out.append(_fit_key(scene, key, data))
    if "model.friction_coefficient" in keys and "material.friction_angle" in keys:
        raise ValueError(
            "--fit model.friction_coefficient,material.friction_angle: allowed one of them "
            "(both are k = tan(friction_angle): one constant)"
        )
    return out


def _fit_key(scene: Scene, key: str, data: FitData) -> FitKey:
    lo, hi, unit = SCENE_RANGE[key]
    why = "the scene's allowed range"
    m, mod = scene.material, scene.model
    ratio = m.buoyant_density / m.mixture_density
    tan_min = math.tan(math.radians(float(np.min(data.slope_deg))))
    tan_max = math.tan(math.radians(float(np.max(data.slope_deg))))
    start = scene_value(scene, key)
    if key == "model.friction_coefficient":
        start = scene.friction_coefficient
        k_max = tan_min / ratio * (1.0 - WINDOW_MARGIN)
        if k_max < hi:
            hi, why = k_max, "below tan(theta) rho/rho' at the lowest slope (theta1 < theta, 33)"
    elif key == "material.friction_angle":
        if mod.friction_coefficient is not None:
            raise ValueError(
                f"--fit material.friction_angle: the scene sets [model] friction_coefficient = "
                f"{mod.friction_coefficient:g}, so the angle does not enter k; allowed "
                "model.friction_coefficient instead"
            )
        a_max = math.degrees(math.atan(tan_min / ratio)) * (1.0 - WINDOW_MARGIN)
        if a_max < hi:
            hi, why = a_max, "below atan(tan(theta) rho/rho') at the lowest slope (33)"
    elif key == "model.mu_s":
        mu_min = tan_min / ratio * (1.0 - WINDOW_MARGIN)
        if mu_min < hi:
            hi, why = mu_min, "below rho tan(theta)/rho' at the lowest slope (steady mu(I))"
    elif key == "model.mu_2":
        mu_max = tan_max / ratio * (1.0 + WINDOW_MARGIN)
        if mu_max > lo:
            lo, why = mu_max, "above rho tan(theta)/rho' at the steepest slope (steady mu(I))"
    elif key == "model.yield_stress":
        rho, g = m.mixture_density, scene.channel.gravity
        bed = rho * g * np.sin(np.radians(data.slope_deg)) * data.depth_m
        hi = float(np.min(bed)) * (1.0 - WINDOW_MARGIN)
        lo = hi * 1e-9
        why = "below the smallest bed shear stress rho g sin(theta) h of the data (a flow)"
    if start is None:
        raise ValueError(f"--fit {key}: the scene has no value for it to start from")
    if not lo < hi:
        raise ValueError(
            f"--fit {key}: empty range ({lo:g}, {hi:g}) {unit}: the data's slopes leave no "
            "steady window for it"
        )
    fk = FitKey(key, float(start), lo, hi, unit, why)
    return fk
