"""Static mesh forces, natural frequencies and the static initial state (docs/model.md §3, §4)."""
from __future__ import annotations

import numpy as np

from .parameters import B_C, N_MESH, resolve_inputs, resolve_params
from .reduced import ReducedModel, reduce
from .segment import position_contact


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
    """Flank of each mesh from the zero-backlash forces: +1 drive, -1 back (zero: drive)."""
    force = (model.stiffness * (model.E @ _static_deflection(model)))[:N_MESH]
    return np.where(force < 0.0, -1, 1)


MAX_CONTACT_ITERATIONS = 16


def static_state(model: ReducedModel, error=None) -> tuple[np.ndarray, np.ndarray]:
    """(x, contact): normalised static equilibrium coordinates and its contact set.

    E^T diag(k a) (E q - s) = Q_red, a_i = 1 for the meshes in contact (and the twists),
    s_i = sigma_i b_i + e_i, e_i the static transmission error at the start [m] (`error`,
    default none; docs/model.md §2.9). With unequal backlashes s is not a compatible
    displacement, so pressing all meshes on their flanks twists the halves: the shift is
    solved, not added, and a mesh whose deflection d_i = delta_i - e_i lands inside its
    backlash is taken out of contact and the set solved again.
    """
    contact = static_contact(model)
    b = model.backlash_norm * B_C
    e = np.zeros(N_MESH) if error is None else np.asarray(error, dtype=float)
    for _ in range(MAX_CONTACT_ITERATIONS):
        active = np.concatenate([contact != 0, np.ones(3, bool)])
        k = model.stiffness * active
        shift = np.concatenate([contact * b + e, np.zeros(3)])
        try:
            q = np.linalg.solve(model.E.T @ (k[:, None] * model.E),
                                model.load + model.E.T @ (k * shift))
        except np.linalg.LinAlgError:
            break
        delta = (model.E @ q)[:N_MESH] - e
        new = np.array([position_contact(d, bi) for d, bi in zip(delta, b)])
        if np.array_equal(new, contact):
            return q / B_C, contact
        contact = new
    raise ValueError("no static equilibrium found for these torques and backlashes (contact set"
                     f" does not settle, last {tuple(contact)}); pass an explicit state0")
