"""The theory summary of a scene: what ``fricoll theory`` prints as JSON."""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import numpy as np

from fricoll.base.errors import BoundaryLayerError
from fricoll.core import theory as th
from fricoll.core.boundary_layer import LayerParameters, for_depth
from fricoll.core.flow import channel_flow, profile_points
from fricoll.core.mu_i import bagnold_flow
from fricoll.core.scene import VISCOUS_CLOSURES, Scene, mid_depth_coulomb_number
from fricoll.core.viscoplastic import viscoplastic_flow

PROFILE_COLUMNS = (
    "y_m",
    "u_m_s",
    "shear_rate_1_s",
    "shear_stress_Pa",
    "effective_normal_stress_Pa",
    "granular_pressure_Pa",
    "coulomb_number",
)


def theory_summary(scene: Scene) -> dict[str, Any]:
    """Critical slopes, regime, discharge, boundary layer, derived constants and defaults."""
    if scene.model.closure in VISCOUS_CLOSURES:
        return _viscous_summary(scene)
    f = channel_flow(scene)
    m = scene.material
    h = scene.channel.depth
    bulk_shear_rate = f.velocity_scale / h
    gap = float(th.mean_gap_ratio(m.solid_fraction, m.random_close_packing))
    nco_mid = mid_depth_coulomb_number(scene)
    out: dict[str, Any] = {
        "scene": scene.name,
        "source": scene.source,
        "closure": scene.model.closure,
        "theta1_deg": f.theta1_deg,
        "theta2_deg": f.theta2_deg,
        "slope_deg": scene.channel.slope,
        "regime": f.regime,
        "discharge_m2_s": f.discharge,
        "solid_mass_flux_kg_m_s": m.particle_density * m.solid_fraction * f.discharge,
        "mean_velocity_m_s": f.mean_velocity,
    }
    p = LayerParameters.from_scene(scene)
    layer: dict[str, Any] = {"thickness_m": p.thickness, "radial_distribution_g0": p.g0}
    try:
        sol = for_depth(p, h)
        layer.update(
            interface_temperature_m2_s2=sol.T0_m2_s2,
            interface_height_m=sol.y0_m,
            interface_velocity_m_s=sol.u_interface_m_s,
            velocity_gain_m_s=sol.velocity_gain_m_s,
            core_mass_flux_kg_m_s=sol.core_mass_flux_kg_m_s,
            layer_mass_flux_kg_m_s=sol.layer_mass_flux_kg_m_s,
            total_mass_flux_kg_m_s=sol.mass_flux_kg_m_s,
            thickness_over_depth=p.thickness / h,
        )
    except BoundaryLayerError as exc:
        layer["error"] = str(exc)
    out["surface_layer_thickness_m"] = p.thickness
    out["boundary_layer"] = layer
    out["derived"] = {
        "mixture_density_kg_m3": f.rho,
        "buoyant_density_kg_m3": f.rho_b,
        "buoyant_over_mixture_density": f.rho_b / f.rho,
        "friction_coefficient_k": f.k,
        "particle_radius_m": f.R,
        "A": f.A,
        "B": f.B,
        "C": f.C,
        "A2C": f.A**2 * f.C,
        "velocity_scale_m_s": f.velocity_scale,
        "dissipation_W_m3": f.dissipation,
        "bed_shear_stress_Pa": f.bed_shear_stress,
        "bed_effective_normal_stress_Pa": float(
            th.effective_normal_stress(0.0, h, f.rho_b, f.g, f.theta)
        ),
        "bed_granular_pressure_Pa": float(
            th.granular_pressure(0.0, h, f.g, f.theta, f.rho, f.rho_b, f.A, f.C, f.k)
        ),
        "bed_shear_rate_1_s": float(f.shear_rate(0.0)),
        "h_over_R": h / f.R,
        "coulomb_number_mid_depth": nco_mid,
        "K1_mid_depth": float(th.k1(nco_mid, f.C, f.rho_p, f.rho)),
        "K2_mid_depth": float(th.k2(nco_mid, f.A, f.C, f.k, f.rho_p, f.rho)),
        "bulk_shear_rate_1_s": bulk_shear_rate,
        "coulomb_number_bulk": float(
            th.coulomb_number(f.rho_p, f.R, bulk_shear_rate, f.rho * f.g * h)
        ),
        "mean_gap_over_radius": gap,
        "bagnold_number_bulk": float(th.bagnold_number(f.rho_p, f.R, bulk_shear_rate, f.mu, gap))
        if 0 < gap < 1
        else math.nan,
        "reynolds_number_particle": float(
            th.particle_reynolds_number(f.rho_p, f.R, bulk_shear_rate, f.mu)
        ),
        "reynolds_number_stress": float(
            th.stress_reynolds_number(f.rho * f.g * h, f.mu, bulk_shear_rate)
        ),
    }
    try:
        b = bagnold_flow(scene)
        out["mu_i"] = {
            "mu_s": scene.model.mu_s,
            "mu_2": scene.model.mu_2,
            "I_0": scene.model.I_0,
            "friction": b.friction,
            "inertial_number": b.inertial_number,
            "discharge_m2_s": b.discharge,
            "mean_velocity_m_s": b.mean_velocity,
            "surface_velocity_m_s": b.surface_velocity,
        }
    except ValueError as exc:
        out["mu_i"] = {"error": str(exc)}
    out["defaults"] = dict(scene.defaults_used)
    out["constants"] = scene.to_dict()
    out["warnings"] = list(scene.warnings)
    return out


_NOT_GRANULAR = "not defined for a verification closure (newtonian, bingham): no granular law"


def _viscous_summary(scene: Scene) -> dict[str, Any]:
    """The summary of a newtonian or bingham scene: the exact film, granular fields null."""
    v = viscoplastic_flow(scene)
    m = scene.material
    return {
        "scene": scene.name,
        "source": scene.source,
        "closure": scene.model.closure,
        "theta1_deg": None,
        "theta2_deg": None,
        "steady_window": _NOT_GRANULAR
        + " (every slope flows"
        + (", if rho g sin(theta) h > yield_stress)" if v.tau_y > 0 else ")"),
        "slope_deg": scene.channel.slope,
        "regime": "viscoplastic plug flow" if v.tau_y > 0 else "viscous film",
        "discharge_m2_s": v.discharge,
        "solid_mass_flux_kg_m_s": m.particle_density * m.solid_fraction * v.discharge,
        "mean_velocity_m_s": v.mean_velocity,
        "surface_velocity_m_s": v.surface_velocity,
        "surface_layer_thickness_m": None,
        "boundary_layer": {"error": _NOT_GRANULAR},
        "derived": {
            "mixture_density_kg_m3": m.mixture_density,
            "downslope_weight_G_Pa_m": v.G,
            "viscosity_Pa_s": v.eta,
            "yield_stress_Pa": v.tau_y,
            "plug_height_m": v.plug_height,
            "plug_thickness_m": v.h - v.plug_height,
            "plug_velocity_m_s": v.plug_velocity,
            "bed_shear_stress_Pa": v.bed_shear_stress,
            "bed_shear_rate_1_s": v.bed_shear_rate,
            "yield_over_bed_stress": v.tau_y / v.bed_shear_stress,
            "reynolds_number_film": m.mixture_density * v.mean_velocity * v.h / v.eta,
        },
        "mu_i": {"error": _NOT_GRANULAR},
        "defaults": dict(scene.defaults_used),
        "constants": scene.to_dict(),
        "warnings": list(scene.warnings),
    }


def write_profile_csv(scene: Scene, path: Path, points: int = 101) -> Path:
    """Write the theory's depth profile, columns :data:`PROFILE_COLUMNS`."""
    y = profile_points(scene.channel.depth, points)
    if scene.model.closure in VISCOUS_CLOSURES:  # no granular pressure nor Coulomb number
        v, c = viscoplastic_flow(scene), scene.channel
        nan = np.full_like(y, np.nan)
        prof = {
            "y_m": y,
            "u_m_s": v.velocity(y),
            "shear_rate_1_s": v.shear_rate(y),
            "shear_stress_Pa": v.shear_stress(y),
            "effective_normal_stress_Pa": th.effective_normal_stress(
                y, c.depth, scene.material.buoyant_density, c.gravity, c.theta
            ),
            "granular_pressure_Pa": nan,
            "coulomb_number": nan,
        }
    else:
        prof = channel_flow(scene).profile(y).columns()
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(PROFILE_COLUMNS)
        for row in zip(*(prof[c] for c in PROFILE_COLUMNS), strict=True):
            w.writerow([f"{v:.10g}" for v in row])
    return path
