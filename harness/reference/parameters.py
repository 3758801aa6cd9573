"""Parameters and inputs of the reference solver: the FMU's public names (docs/model.md §5), checked.

A caller passes plain dicts keyed by the FMU's parameter and input names; keys left out take the
baseline value (docs/model.md §3), unknown keys raise. `resolve_params` turns the dict into a frozen
`GearTrain` of SI arrays that the rest of the package reads.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

N_MESH = 4
N_TWIST = 3
N_HARMONIC = 5
B_C = 5e-5  # m, normalising backlash b_c (docs/model.md §6), fixed across every study

BASELINE: dict[str, float] = {
    "z_a": 55, "z_b": 55, "z_c": 55,
    "beta": math.radians(15.0),
    "r_a": 0.1, "r_b": 0.1, "r_c": 0.1,
    "J_a1": 0.09, "J_a2": 0.09, "J_b1": 0.09, "J_b2": 0.09, "J_c1": 0.09, "J_c2": 0.09,
    **{f"k_mean[{i}]": 5e8 for i in range(1, N_MESH + 1)},
    **{f"kappa[{j}]": (0.2 if j == 1 else 0.0) for j in range(1, N_HARMONIC + 1)},
    **{f"psi[{j}]": 0.0 for j in range(1, N_HARMONIC + 1)},
    **{f"phi0[{i}]": 0.0 for i in range(1, N_MESH + 1)},
    **{f"k_twist[{j}]": 1e8 for j in range(1, N_TWIST + 1)},
    **{f"b[{i}]": 5e-5 for i in range(1, N_MESH + 1)},
    "zeta_mesh": 0.02, "zeta_twist": 0.02,
}
BASELINE_INPUTS: dict[str, float] = {"tau_in": 100.0, "tau_load1": 50.0, "tau_load2": 50.0}

# FMU parameters the reference accepts so a caller can pass the FMU's own dict: the rigid-body
# speed and the FMU's solver tolerances do not enter the reduced (relative) equations.
FMU_ONLY = ("w_in_start", "rtol", "atol")
# The static transmission error (docs/model.md §2.9): e_i = sum_j ste[j] cos(j phi_i +
# ste_phase[j]). Optional keys, 0 when left out (an FMU that does not declare them has none).
STE_AMPLITUDES = tuple(f"ste[{j}]" for j in range(1, N_HARMONIC + 1))
STE_PHASES = tuple(f"ste_phase[{j}]" for j in range(1, N_HARMONIC + 1))
STE_DEFAULTS = {**{k: 0.0 for k in STE_AMPLITUDES}, **{k: 0.0 for k in STE_PHASES}}
STE_MAX = 1e-4          # m, docs/model.md §2.9: five times the largest measured gear STE
PRESCRIBED_PHASE = 0  # mesh_phase_source = 0; rotation (1) needs the absolute angle: out of scope

HALVES = ("a1", "a2", "b1", "b2", "c1", "c2")


@dataclass(frozen=True)
class GearTrain:
    """Resolved parameters in SI units; arrays are indexed mesh 0..3, twist 0..2, half 0..5."""
    z: tuple[int, int, int]
    beta: float
    radius: np.ndarray      # (6,) base radius of each half a1 a2 b1 b2 c1 c2
    inertia: np.ndarray     # (6,)
    k_mean: np.ndarray      # (4,)
    kappa: np.ndarray       # (5,)
    psi: np.ndarray         # (5,)
    phi0: np.ndarray        # (4,)
    k_twist: np.ndarray     # (3,)
    backlash: np.ndarray    # (4,) half backlash b_i
    zeta_mesh: float
    zeta_twist: float
    ste: np.ndarray = field(default_factory=lambda: np.zeros(N_HARMONIC))        # (5,) [m]
    ste_phase: np.ndarray = field(default_factory=lambda: np.zeros(N_HARMONIC))  # (5,) [rad]


@dataclass(frozen=True)
class Torques:
    tau_in: float
    tau_load1: float
    tau_load2: float


def _finite(name: str, value) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return x


def _at_least(name: str, value, low: float, strict: bool) -> float:
    x = _finite(name, value)
    if x < low or (strict and x == low):
        sign = ">" if strict else ">="
        raise ValueError(f"{name} must be {sign} {low:g}, got {x!r}")
    return x


def _merge(given: dict, defaults: dict, what: str, extra=()) -> dict:
    if not isinstance(given, dict):
        raise ValueError(f"{what} must be a dict keyed by FMU names, got {type(given).__name__}")
    unknown = [k for k in given if k not in defaults and k not in extra]
    if unknown:
        raise ValueError(f"unknown {what} key {unknown[0]!r}; allowed: {sorted(defaults)}"
                         f" (and {list(extra)})")
    return {**defaults, **given}


def _indexed(p: dict, name: str, n: int) -> list:
    return [p[f"{name}[{i}]"] for i in range(1, n + 1)]


def _teeth(name: str, value) -> int:
    x = _at_least(name, value, 1.0, strict=False)
    if x != int(x):
        raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
    return int(x)


def _check_phase_source(p: dict) -> None:
    source = p.get("mesh_phase_source", PRESCRIBED_PHASE)
    if _finite("mesh_phase_source", source) != PRESCRIBED_PHASE:
        raise ValueError("mesh_phase_source must be 0 (prescribed by f_mesh) for the reference;"
                         f" got {source!r} (rotation mode is out of scope)")
    for key in FMU_ONLY:
        if key in p:
            _finite(key, p[key])


def resolve_params(params: dict | None = None) -> GearTrain:
    """Check `params` (FMU names, missing keys = BASELINE) and return a GearTrain."""
    p = _merge(params or {}, {**BASELINE, **STE_DEFAULTS}, "parameter",
               extra=FMU_ONLY + ("mesh_phase_source",))
    _check_phase_source(p)
    beta = _finite("beta", p["beta"])
    if not 0.0 <= beta < 0.5 * math.pi:
        raise ValueError(f"beta must be in [0, pi/2) rad, got {beta!r}")
    radius = {x: _at_least(f"r_{x}", p[f"r_{x}"], 0.0, strict=True) for x in "abc"}
    kappa = np.array([_finite(f"kappa[{j}]", v) for j, v in
                      enumerate(_indexed(p, "kappa", N_HARMONIC), 1)])
    if np.abs(kappa).sum() >= 1.0:
        raise ValueError("sum of |kappa[1..5]| must be < 1 so the mesh stiffness stays positive,"
                         f" got {np.abs(kappa).sum():g}")
    return GearTrain(
        z=tuple(_teeth(f"z_{x}", p[f"z_{x}"]) for x in "abc"),
        beta=beta,
        radius=np.array([radius[h[0]] for h in HALVES]),
        inertia=np.array([_at_least(f"J_{h}", p[f"J_{h}"], 0.0, True) for h in HALVES]),
        k_mean=_array(p, "k_mean", N_MESH, 0.0, strict=True),
        kappa=kappa,
        psi=np.array([_finite(f"psi[{j}]", v) for j, v in
                      enumerate(_indexed(p, "psi", N_HARMONIC), 1)]),
        phi0=np.array([_finite(f"phi0[{i}]", v) for i, v in
                       enumerate(_indexed(p, "phi0", N_MESH), 1)]),
        k_twist=_array(p, "k_twist", N_TWIST, 0.0, strict=False),
        backlash=_array(p, "b", N_MESH, 0.0, strict=False),
        zeta_mesh=_at_least("zeta_mesh", p["zeta_mesh"], 0.0, strict=False),
        zeta_twist=_at_least("zeta_twist", p["zeta_twist"], 0.0, strict=False),
        ste=np.array([_within(k, p[k], 0.0, STE_MAX, "m") for k in STE_AMPLITUDES]),
        ste_phase=np.array([_within(k, p[k], -2.0 * math.pi, 2.0 * math.pi, "rad")
                            for k in STE_PHASES]),
    )


def _within(name: str, value, low: float, high: float, unit: str) -> float:
    x = _finite(name, value)
    if not low <= x <= high:
        raise ValueError(f"{name} = {x!r} {unit} is out of range: allowed [{low:g}, {high:g}] "
                         f"{unit} (docs/model.md §2.9)")
    return x


def _array(p: dict, name: str, n: int, low: float, strict: bool) -> np.ndarray:
    return np.array([_at_least(f"{name}[{i}]", v, low, strict)
                     for i, v in enumerate(_indexed(p, name, n), 1)])


def resolve_inputs(inputs: dict | None = None) -> Torques:
    """Check the torque inputs (FMU names, N.m; missing keys = baseline start values)."""
    q = _merge(inputs or {}, BASELINE_INPUTS, "input")
    return Torques(*(_finite(k, q[k]) for k in BASELINE_INPUTS))
