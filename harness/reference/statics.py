"""Static mesh forces, natural frequencies and the static initial state (SPEC §3, §4)."""
from __future__ import annotations

import numpy as np

from .parameters import B_C, N_MESH, resolve_inputs, resolve_params
from .reduced import ReducedModel, reduce


def _static_deflection(model: ReducedModel) -> np.ndarray:
    """q_s with K q_s = Q_red: all four meshes loaded, deflection measured past the backlash."""
    return np.linalg.solve(model.K, model.load)


def static_mesh_forces(params: dict | None = None, tau_in: float = 100.0,
                       tau_load1: float = 50.0, tau_load2: float = 50.0) -> np.ndarray:
    """Normal forces F_1..4 [N] of the statically indeterminate train, mean stiffness.

    The backlash only shifts each spring (delta_i - sigma_i b_i), so the forces are the same for
    either flank. With unbalanced torques the train accelerates and these are the quasi-static
    forces in the accelerating train (the rigid-body inertia load is part of Q_red).
    """
    model = reduce(resolve_params(params),
                   resolve_inputs(dict(tau_in=tau_in, tau_load1=tau_load1, tau_load2=tau_load2)))
    deflection = model.E @ _static_deflection(model)
    return (model.stiffness * deflection)[:N_MESH]


def modal_frequencies(params: dict | None = None) -> np.ndarray:
    """The 5 elastic natural frequencies [Hz], undamped, mean stiffness, all meshes in contact."""
    model = reduce(resolve_params(params), resolve_inputs())
    omega2 = np.linalg.eigvals(np.linalg.solve(model.M, model.K)).real
    return np.sort(np.sqrt(np.clip(omega2, 0.0, None))) / (2.0 * np.pi)


def static_contact(model: ReducedModel) -> np.ndarray:
    """Flank of each mesh at static equilibrium: +1 drive, -1 back (zero force counts as drive)."""
    force = (model.stiffness * (model.E @ _static_deflection(model)))[:N_MESH]
    return np.where(force < 0.0, -1, 1)


def static_state(model: ReducedModel) -> tuple[np.ndarray, np.ndarray]:
    """(x, contact): normalised static coordinates with the meshes pressed on their flanks.

    E^T diag(k) (E q - s) = Q_red with s_i = sigma_i b_i for the meshes, 0 for the twists.
    With unequal backlashes the shift moves the twist springs too, so it is solved, not added.
    """
    contact = static_contact(model)
    shift = np.zeros(7)
    shift[:N_MESH] = contact * model.backlash_norm * B_C
    q = np.linalg.solve(model.K, model.load + model.E.T @ (model.stiffness * shift))
    return q / B_C, contact
