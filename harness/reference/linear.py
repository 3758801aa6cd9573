"""The exact steady response of the linear train to its static transmission error
(docs/model.md §2.9): mean stiffness (kappa = 0), every mesh on its drive flank throughout.

Written from the reduced equations in SI (reduced.py: q = delta_1..4, delta_6), not from the
event-driven solver, so the two check each other. With d = E q - e the mesh deflections,

    M q'' + E^T C (E q' - e') + E^T K (E q - e - s b) = Q_red,

K, C diagonal over the seven relative coordinates (e = 0 for the twists), so the dynamic part
q = q_s + q_d obeys M q_d'' + E^T C E q_d' + E^T K E q_d = E^T (K e + C e'). Harmonic j of the
error, e_i = Re(eps_j exp(i (j phi_i + chi_j))), phi_i = w t + phi0_i, w = 2 pi f_mesh, gives

    q_j = (E^T (K + i j w C) E - (j w)^2 M)^-1  E^T (K + i j w C) e_j,
    F_i(t) - F_s,i = sum_j Re((k_i + i j w c_i) (E_i q_j - e_ij) exp(i j w t)).

The dynamic part of F_max is the largest of the last over a mesh period (with one harmonic,
|(k_i + i w c_i)(E_i q_1 - e_i1)|).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .parameters import B_C, N_HARMONIC, N_MESH, resolve_inputs, resolve_params
from .reduced import reduce
from .statics import static_state

SAMPLES = 4096          # per mesh period, for the extremes of a multi-harmonic response


class LinearResponseError(ValueError):
    """The linear response does not describe these parameters (the message says why)."""


@dataclass(frozen=True)
class LinearResponse:
    f_mesh: float                   # Hz
    static_force: np.ndarray        # (4,) F_s,i = k_i (d_s,i - b_i) [N]
    dynamic_force_max: np.ndarray   # (4,) max over a period of F_i - F_s,i [N]
    dynamic_force_min: np.ndarray   # (4,) min over a period of F_i - F_s,i [N]
    deflection_min: np.ndarray      # (4,) min over a period of d_i - b_i [m] (> 0: in contact)
    harmonics: np.ndarray           # (5, 5) complex q_j [m], row j-1

    @property
    def force_max(self) -> np.ndarray:
        """F_max over a period [N]: the static force plus the dynamic part."""
        return self.static_force + self.dynamic_force_max


def linear_response(params: dict | None = None, inputs: dict | None = None,
                    f_mesh: float = 550.0) -> LinearResponse:
    """The steady periodic response of the linear train at mesh frequency f_mesh [Hz]."""
    train, torques = resolve_params(params), resolve_inputs(inputs)
    if np.any(train.kappa != 0.0):
        raise LinearResponseError("the linear response needs a constant mesh stiffness: "
                                  f"kappa = {train.kappa.tolist()}, give kappa[1..5] = 0")
    f_mesh = float(f_mesh)
    if not np.isfinite(f_mesh) or f_mesh <= 0.0:
        raise LinearResponseError(f"f_mesh must be finite and > 0 Hz, got {f_mesh!r}")
    model = reduce(train, torques)
    x_s, contact = static_state(model)
    if np.any(contact != 1):
        raise LinearResponseError(f"the static state has meshes off their drive flanks "
                                  f"(contact {tuple(int(c) for c in contact)}): not linear")
    e_map, k, c = model.E, model.stiffness, model.damping
    d_static = (e_map @ (x_s * B_C))[:N_MESH]
    static_force = k[:N_MESH] * (d_static - train.backlash)
    w = 2.0 * np.pi * f_mesh
    harmonics = np.zeros((N_HARMONIC, 5), dtype=complex)
    mesh_parts = np.zeros((N_HARMONIC, N_MESH), dtype=complex)   # E_i q_j - e_ij
    force_parts = np.zeros((N_HARMONIC, N_MESH), dtype=complex)
    for j in range(1, N_HARMONIC + 1):
        amplitude = train.ste[j - 1]
        if amplitude == 0.0:
            continue
        error = np.zeros(7, dtype=complex)
        error[:N_MESH] = amplitude * np.exp(1j * (j * train.phi0 + train.ste_phase[j - 1]))
        gain = k + 1j * j * w * c                  # the mesh's spring and damper at j w
        system = e_map.T @ (gain[:, None] * e_map) - (j * w) ** 2 * model.M
        q_j = np.linalg.solve(system, e_map.T @ (gain * error))
        harmonics[j - 1] = q_j
        mesh_parts[j - 1] = (e_map @ q_j)[:N_MESH] - error[:N_MESH]
        force_parts[j - 1] = gain[:N_MESH] * mesh_parts[j - 1]
    phase = np.exp(1j * np.outer(np.arange(1, N_HARMONIC + 1),
                                 np.linspace(0.0, 2.0 * np.pi, SAMPLES, endpoint=False)))
    force = np.real(force_parts.T @ phase)                    # (4, SAMPLES)
    deflection = d_static[:, None] + np.real(mesh_parts.T @ phase)
    single = np.count_nonzero(train.ste) == 1 and train.ste[0] != 0.0
    peak = np.abs(force_parts[0]) if single else force.max(axis=1)
    trough = -np.abs(force_parts[0]) if single else force.min(axis=1)
    gap = deflection.min(axis=1) - train.backlash
    if single:
        gap = d_static - np.abs(mesh_parts[0]) - train.backlash
    if np.any(gap <= 0.0):
        raise LinearResponseError(f"at {f_mesh:g} Hz the response leaves a drive flank (smallest "
                                  f"d - b: {gap.min():.3g} m): the teeth separate, the linear "
                                  "response does not hold")
    return LinearResponse(f_mesh, static_force, peak, trough, gap, harmonics)
