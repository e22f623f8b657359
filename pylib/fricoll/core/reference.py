"""The analytic steady profile an OpenFOAM run is validated against, for every closure."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from fricoll.core.flow import channel_flow
from fricoll.core.mu_i import bagnold_flow
from fricoll.core.scene import VISCOUS_CLOSURES, Scene
from fricoll.core.theory import FloatArray
from fricoll.core.viscoplastic import viscoplastic_flow


@dataclass(frozen=True)
class Reference:
    """Closure-independent view of the analytic solution of one scene."""

    closure: str
    h: float  #: depth [m]
    discharge: float  #: q [m^2/s] (eq 31, the Bagnold q for mu(I), the exact film otherwise)
    bed_shear_stress: float  #: tau(0) (eq 23) [Pa]
    bed_shear_rate: float  #: gammadot(0) [1/s]
    bed_viscosity: float  #: tau(0)/(rho gammadot(0)) [m^2/s]
    _scene: Scene

    def _flow(self):  # type: ignore[no-untyped-def]
        if self.closure == "mu-i":
            return bagnold_flow(self._scene)
        if self.closure in VISCOUS_CLOSURES:
            return viscoplastic_flow(self._scene)
        return channel_flow(self._scene)

    def velocity(self, y: ArrayLike) -> FloatArray:
        """u(y) [m/s]."""
        return self._flow().velocity(y)  # type: ignore[no-any-return]

    def cell_means(self, faces: ArrayLike) -> FloatArray:
        """Mean velocity over each cell between consecutive face heights [m/s]."""
        return self._flow().cell_means(faces)  # type: ignore[no-any-return]


def reference(scene: Scene) -> Reference:
    """Analytic solution for ``scene`` with its own closure."""
    m, c = scene.material, scene.channel
    h = c.depth
    tau0 = m.mixture_density * c.gravity * math.sin(c.theta) * h
    if scene.model.closure == "mu-i":
        b = bagnold_flow(scene)
        q, gd0 = b.discharge, float(b.shear_rate(0.0))
    elif scene.model.closure in VISCOUS_CLOSURES:
        v = viscoplastic_flow(scene)
        q, gd0 = v.discharge, v.bed_shear_rate
    else:
        f = channel_flow(scene)
        q, gd0 = f.discharge, float(f.shear_rate(0.0))
    return Reference(
        closure=scene.model.closure,
        h=h,
        discharge=q,
        bed_shear_stress=tau0,
        bed_shear_rate=gd0,
        bed_viscosity=tau0 / (m.mixture_density * gd0),
        _scene=scene,
    )


def graded_faces(h: float, cells: int, grading: float) -> FloatArray:
    """Face heights of blockMesh's simpleGrading: geometric cell sizes, last/first = grading."""
    if abs(grading - 1.0) < 1e-12:
        return np.linspace(0.0, h, cells + 1)
    lam = grading ** (1.0 / (cells - 1))
    i = np.arange(cells + 1)
    faces = h * (lam**i - 1.0) / (lam**cells - 1.0)
    faces[-1] = h
    return faces
