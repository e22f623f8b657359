"""The air's escape through a dry granular packing (docs/model.md section 13).

A VOF solver keeps the air a spreading granular flow closes over (at the foot of a collapsing
column, under an overriding front) as pockets that lift the deposit off the bed. Between real dry
grains the air leaves through the pores: the grains' buoyant weight, no longer carried by
contacts over a pocket, drives it up at Darcy's flux

    w = k phi (rho_p - rho_f) g / mu_f                                   [m/s]

with the Kozeny-Carman permeability of a packing of spheres of diameter d at solid fraction phi,

    k = d^2 (1 - phi)^3 / (180 phi^2)                                    [m^2].

The 1.15 mm glass beads of Lajeunesse et al. (2005) at phi = 0.6 in air: k = 1.3e-9 m^2 and
w = 1.1 m/s, the speed of the collapse itself; the 5 mm grains of Lagree et al. (2011): 20 m/s.
"""

from __future__ import annotations

#: the Kozeny-Carman constant of a random packing of spheres [-]
KOZENY_CARMAN = 180.0


def kozeny_carman_permeability(diameter: float, solid_fraction: float) -> float:
    """k = d^2 (1 - phi)^3 / (180 phi^2) [m^2] for spheres of ``diameter`` d [m]."""
    phi = solid_fraction  # divided by phi twice: phi^2 of a tiny phi would underflow to 0
    return diameter**2 * (1.0 - phi) ** 3 / (KOZENY_CARMAN * phi) / phi


def percolation_velocity(
    diameter: float,
    solid_fraction: float,
    particle_density: float,
    fluid_density: float,
    fluid_viscosity: float,
    gravity: float,
) -> float:
    """Darcy's flux w = k phi (rho_p - rho_f) g / mu_f [m/s] of the pore fluid (viscosity mu_f
    [Pa s]) out of a packing whose buoyant weight it carries."""
    k = kozeny_carman_permeability(diameter, solid_fraction)
    return k * solid_fraction * (particle_density - fluid_density) * gravity / fluid_viscosity
