"""The absolute 6-DOF model of docs/model.md §2 assembled from the FMU's parameter names, once
for the harness (the reference solver has its own, written again from the model document).

    model = six_dof(values)     # masses m, the map delta = D u, stiffnesses k, dampings c

The six halves a1 … c2 move along their lines of action (u = r θ, equivalent masses J/r²);
δ1..δ4 are the meshes (cos β on both halves), δ5..δ7 the couplings between the halves of
each gear. `values` holds FMU names: beta, r_a r_b r_c, J_a1 … J_c2, k_mean[1..4],
k_twist[1..3] and, for the dampings, zeta_mesh and zeta_twist.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Optional

import numpy as np

HALVES = ("a1", "a2", "b1", "b2", "c1", "c2")
MESH_HALVES = ((0, 2), (1, 3), (2, 4), (3, 5))     # a1-b1, a2-b2, b1-c1, b2-c2
TWIST_HALVES = ((0, 1), (2, 3), (4, 5))            # a1-a2, b1-b2, c1-c2


@dataclass(frozen=True)
class SixDof:
    m: np.ndarray                    # (6,) equivalent masses of the halves [kg]
    D: np.ndarray                    # (7, 6) delta = D u
    k: np.ndarray                    # (7,) mean mesh and coupling stiffnesses [N/m]
    c: Optional[np.ndarray]          # (7,) their dampings [N s/m] (None without the zetas)


def six_dof(values: Mapping[str, float]) -> SixDof:
    radius = {"a": values["r_a"], "b": values["r_b"], "c": values["r_c"]}
    m = np.array([values[f"J_{h}"] / radius[h[0]] ** 2 for h in HALVES])
    cb = math.cos(values["beta"])
    d = np.zeros((7, 6))
    for row, (i, j) in enumerate(MESH_HALVES):
        d[row, i] = d[row, j] = cb
    for row, (i, j) in enumerate(TWIST_HALVES, start=len(MESH_HALVES)):
        d[row, i], d[row, j] = 1.0, -1.0
    k = np.array([values[f"k_mean[{i}]"] for i in range(1, 5)]
                 + [values[f"k_twist[{j}]"] for j in range(1, 4)])
    c = None
    if "zeta_mesh" in values and "zeta_twist" in values:
        zeta = np.array([values["zeta_mesh"]] * 4 + [values["zeta_twist"]] * 3)
        pair_m = np.array([m[i] * m[j] / (m[i] + m[j]) for i, j in MESH_HALVES + TWIST_HALVES])
        c = 2.0 * zeta * np.sqrt(k * pair_m)
    return SixDof(m, d, k, c)
