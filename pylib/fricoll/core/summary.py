"""The theory summary of a scene: what ``fricoll theory`` prints as JSON."""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

from fricoll.base.errors import BoundaryLayerError
from fricoll.core import theory as th
from fricoll.core.boundary_layer import LayerParameters, for_depth
from fricoll.core.flow import channel_flow, profile_points
from fricoll.core.mu_i import bagnold_flow
from fricoll.core.scene import Scene, mid_depth_coulomb_number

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


def write_profile_csv(scene: Scene, path: Path, points: int = 101) -> Path:
    """Write the theory's depth profile, columns :data:`PROFILE_COLUMNS`."""
    prof = channel_flow(scene).profile(profile_points(scene.channel.depth, points)).columns()
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(PROFILE_COLUMNS)
        for row in zip(*(prof[c] for c in PROFILE_COLUMNS), strict=True):
            w.writerow([f"{v:.10g}" for v in row])
    return path
