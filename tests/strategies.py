"""Hypothesis strategies of valid scenes, shared by the property tests.

The critical slopes used to place the slope inside the steady window are computed here from
eq (33) written out by hand, not with fricoll's own functions.
"""

from __future__ import annotations

import math
from typing import Any

from hypothesis import strategies as st

from fricoll.core.scene import Scene, parse_scene

# The profile CSV columns issue 2 names (a contract: spelled here, not taken from fricoll).
PROFILE_COLUMNS = [
    "y_m",
    "u_m_s",
    "shear_rate_1_s",
    "shear_stress_Pa",
    "effective_normal_stress_Pa",
    "granular_pressure_Pa",
    "coulomb_number",
]


def _fraction(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


@st.composite
def material_tables(draw: st.DrawFn) -> dict[str, Any]:
    """A [material] table of heavy particles in a lighter fluid, phi below close packing."""
    rho_f = draw(_fraction(1.0, 1500.0))
    rho_p = rho_f * draw(_fraction(1.1, 8.0))
    return {
        "particle_density": rho_p,
        "fluid_density": rho_f,
        "fluid_viscosity": draw(_fraction(1e-5, 1e-1)),
        "particle_diameter": draw(_fraction(1e-4, 3e-2)),
        "solid_fraction": draw(_fraction(0.45, 0.62)),
        "friction_angle": draw(_fraction(15.0, 45.0)),
    }


def _hand_window(mat: dict[str, Any], A: float, C: float) -> tuple[float, float]:
    """(theta1, theta2) [deg] from eq (33), by hand."""
    phi = mat["solid_fraction"]
    rho = phi * mat["particle_density"] + (1 - phi) * mat["fluid_density"]
    rho_b = phi * (mat["particle_density"] - mat["fluid_density"])
    k = math.tan(math.radians(mat["friction_angle"]))
    t1 = k * rho_b / rho
    t2 = rho_b / rho * (1 / (A * A * C) + k)
    return math.degrees(math.atan(t1)), math.degrees(math.atan(t2))


@st.composite
def fc_scene_dicts(draw: st.DrawFn) -> dict[str, Any]:
    """Mapping of a valid frictional-collisional scene, slope strictly inside (theta1, theta2),
    depth between 25 and 2000 particle radii."""
    mat = draw(material_tables())
    A = draw(_fraction(0.3, 3.0))
    C = draw(_fraction(0.1, 2.0))
    t1, t2 = _hand_window(mat, A, C)
    slope = t1 + draw(_fraction(0.05, 0.95)) * (t2 - t1)
    radius = 0.5 * mat["particle_diameter"]
    depth = radius * draw(_fraction(25.0, 2000.0))
    return {
        "name": "hyp-scene",
        "material": mat,
        "model": {"A": A, "C": C},
        "channel": {"slope": slope, "depth": depth, "gravity": draw(_fraction(1.0, 25.0))},
        "boundary_layer": {
            "restitution": draw(_fraction(0.5, 0.99)),
            "wall_restitution": draw(_fraction(0.5, 0.99)),
            "radial_distribution": draw(st.sampled_from(["carnahan-starling", "lun-savage"])),
        },
    }


def fc_scenes() -> st.SearchStrategy[Scene]:
    """Valid frictional-collisional scenes."""
    return fc_scene_dicts().map(lambda d: parse_scene(d, source="hypothesis.toml"))


@st.composite
def mu_i_scene_dicts(draw: st.DrawFn) -> dict[str, Any]:
    """Mapping of a valid mu(I) scene, slope strictly inside (theta_s, theta_2) where
    tan(theta_s) = mu_s rho'/rho and tan(theta_2) = mu_2 rho'/rho."""
    mat = draw(material_tables())
    mu_s = draw(_fraction(0.2, 0.6))
    mu_2 = mu_s + draw(_fraction(0.05, 0.5))
    phi = mat["solid_fraction"]
    rho = phi * mat["particle_density"] + (1 - phi) * mat["fluid_density"]
    ratio = phi * (mat["particle_density"] - mat["fluid_density"]) / rho
    lo = math.degrees(math.atan(mu_s * ratio))
    hi = math.degrees(math.atan(mu_2 * ratio))
    slope = lo + draw(_fraction(0.05, 0.95)) * (hi - lo)
    depth = 0.5 * mat["particle_diameter"] * draw(_fraction(25.0, 2000.0))
    return {
        "name": "hyp-mu-i",
        "material": mat,
        "model": {"closure": "mu-i", "mu_s": mu_s, "mu_2": mu_2, "I_0": draw(_fraction(0.05, 1.0))},
        "channel": {"slope": slope, "depth": depth},
    }


def mu_i_scenes() -> st.SearchStrategy[Scene]:
    """Valid mu(I) scenes."""
    return mu_i_scene_dicts().map(lambda d: parse_scene(d, source="hypothesis.toml"))


FILM_DEPTH = 0.01  #: m, depth of the verification films (tests/test_viscoplastic*.py)


def film_scene(closure: str, **model: Any) -> Scene:
    """A 1 cm film of the verification closure ``closure`` at 25 deg (``solver={...}`` too)."""
    solver = model.pop("solver", {})
    return parse_scene(
        {
            "name": f"{closure}-film",
            "material": {
                "particle_density": 2500.0,
                "fluid_density": 1000.0,
                "fluid_viscosity": 1e-3,
                "particle_diameter": 1e-3,
                "solid_fraction": 0.5,
                "friction_angle": 25.0,
            },
            "model": {"closure": closure, **model},
            "channel": {"slope": 25.0, "depth": FILM_DEPTH},
            "solver": solver,
        }
    )
