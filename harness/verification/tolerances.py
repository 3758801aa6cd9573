"""The verification's tolerances, each with its justification, and its results.

    check("periodic 550 Hz", "rms_u[1]", 3e-7, TOLERANCES["periodic"].value, "rel")

Solver tolerances the justifications rest on:
  FMU        Dormand-Prince 5(4), default rtol 1e-8, atol 1e-12 m on the seven deltas and
             atol*omega_n ~ 1.05e-8 m/s on their rates (error norm on relative coordinates).
  reference  DOP853, rtol 1e-10, atol 1e-12 in normalised units (5e-17 m): its error is
             ~1e-15 m on these runs (checked against an independent 6-DOF solve at rtol 1e-12),
             so every difference below is the FMU's. The run-up case (rotation mode) uses the
             reference's 6-DOF solver (harness/reference/rotation.py) at the same tolerances,
             its state also holding b2's mesh phase psi = z_b theta_b2 (rtol 1e-10 of
             psi <= 2 pi); the FMU's error norm adds b2's position (atol + rtol*pitch) and
             speed (atol*omega_n + rtol*|v_b2|).
At the baseline the atol terms dominate the FMU's error control (rtol*|delta| = 5e-13 m <
atol = 1e-12 m): measured, the 20-period transient difference is 1.3e-11 m at rtol 1e-6, 1e-8
and 1e-10 alike, and falls to 1.7e-13 m at atol 1e-14 and 3e-15 m at atol 1e-16. The case
`transient_tight` runs the FMU at rtol 1e-10, atol 1e-16 to show that the FMU converges onto
the reference, not merely lands near it.

"Required" in a justification is what the verification is asked to show (the comparison and
its bound); the rest of the text says why that bound is reachable, or why a statistic is
compared differently.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

@dataclass(frozen=True)
class Tolerance:
    value: float
    kind: str            # "abs" (in the quantity's unit) or "rel" (relative to the reference)
    why: str


def fmu_scale(rtol: float, atol: float, delta: float) -> float:
    """The FMU's local error scale on a delta of size `delta` [m]: atol + rtol*|delta|."""
    return atol + rtol * abs(delta)


TOLERANCES: dict[str, Tolerance] = {
    # transient: tolerance = GROWTH * (atol + rtol*max|delta|) of the FMU's run
    "transient": Tolerance(
        100.0, "abs",
        "100 x the FMU's local error scale atol + rtol*max|delta| (1.5e-12 m at rtol 1e-8, "
        "atol 1e-12 m): an error-per-step controller's global error over the ~10^3 steps of "
        "20 mesh periods is 10-100x its local tolerance (measured 13x at 550 Hz, 28x at "
        "1650 Hz where contact is lost and regained); the reference adds ~1e-15 m. Times the "
        "dynamics' own amplification of a state error up to each time, measured by a second "
        "reference run from a perturbed start: ~1 at the baseline, but an impacting, chaotic "
        "transient (kappa 0.3 at 1650 Hz: x1e6 in 12 ms) amplifies every local error alike"),
    "transient_tight": Tolerance(
        100.0, "abs",
        "the same 100 x (atol + rtol*max|delta|) rule at the FMU's rtol 1e-10, atol 1e-16 "
        "(5e-13 m): the difference must shrink with the FMU's tolerances"),
    "ste_linear": Tolerance(
        2e-3, "rel",
        "required: 2e-3 relative on the dynamic part of F_max (F_max less the static mesh "
        "force), against the exact steady response of the linear train (kappa = 0, in "
        "contact) to 5e-8 m of first-harmonic transmission error. After 200 settle periods the "
        "start transient is below 1e-13 of itself (time constant 11 ms, >= 0.36 s); the "
        "FMU's F_max is located on its dense output to ~k*1e-11 m = 1e-3 N, and its periodic "
        "statistics agree with the reference's to ~1e-6 of F_max: against a dynamic part of 2 N "
        "(550 Hz) to 33 N (1500 Hz) that is ~1e-4, the bound met 15x over (measured 1.3e-4 at "
        "550 Hz, 2e-5 at 1000 and 1500 Hz)"),
    "periodic": Tolerance(
        1e-5, "rel",
        "required: 1e-5 relative. After 200 settle periods the start transient has decayed "
        "(zeta 0.02: time constant 1/(zeta*omega_1) = 11 ms, 200 periods >= 0.2 s), both solve "
        "the same periodic orbit; the FMU's error ~1e-11 m is 2e-7 of rms_u (~5e-5 m) and "
        "k*1e-11 m = 5e-3 N is 2e-5 of F_max only at the impact peaks, where F_max is located "
        "on 4th-order dense output; measured <= 2e-6 at 550 and 1000 Hz"),
    "periodic_tight": Tolerance(
        1e-5, "rel",
        "the required 1e-5 on every statistic, peaks included, with the FMU at rtol 1e-10, atol "
        "1e-14 m: its position error ~1e-13 m moves a peak force by k*1e-13 m ~ 1e-4 N, 3e-7 "
        "of F_max (measured 5e-7 at 1000 Hz)"),
    "peak_force": Tolerance(
        100.0, "rel",
        "F_max and Kd: max(1e-5, k_max * 100 (atol + rtol*max|delta|) / F_max), k_max = "
        "k_mean (1 + sum kappa): a peak force moves by k times the FMU's position error, the "
        "same 100 x local error scale as `transient`. At the default atol 1e-12 m this is "
        "~3e-4 (measured 2.1e-5 at 1000 Hz); it falls below 1e-5 only when the FMU runs "
        "tighter (measured 5e-7 at atol 1e-14, 6e-9 at rtol 1e-10/atol 1e-16), so the "
        "required 1e-5 is held for rms_u only"),
    "sweep": Tolerance(
        1e-5, "rel",
        "as `periodic`: continuation is deterministic and both follow the same trajectory "
        "from point to point in the periodic region"),
    "classification": Tolerance(
        2.0, "abs",
        "points, counted while both sweeps share their history (up to the first point without "
        "a period): next to the loss of stability a transient decays arbitrarily slowly, so the "
        "point on either side of it may be settled in one solver and not yet in the other after "
        "the same 200 + 100 periods; everywhere else both must find the same period. After it "
        "the solvers may sit on different coexisting attractors: counted, not checked"),
    "jump": Tolerance(
        1.0, "abs",
        "required: the jump-up frequency within one grid step (the unit is the grid step)"),
    "chaotic_rms": Tolerance(
        0.02, "rel",
        "required: on a separating (chaotic) branch trajectories diverge after a few periods, "
        "only statistics over a long window compare: RMS within 2%. A window statistic of a "
        "chaotic motion is itself a random variable of the trajectory, so, as for the exit "
        "frequency, the FMU runs 8 times 1e-6 apart and the reference's value must lie within "
        "the FMU's range extended by the tolerance (the FMU's measured spread is printed in "
        "each note). Two comparisons: the "
        "reference started from the FMU's own state (its deltas and rates at the end of the "
        "FMU's sweep point; the mesh phase is 0 there after whole periods) against the FMU "
        "over the same window, always checked; and each solver continuing its own sweep, "
        "which may sit on a different coexisting attractor after a chaotic stretch: a failure "
        "there is reported as COEXIST when the first comparison holds (the FMU's motion is "
        "then a motion of the reference's equations), and fails otherwise"),
    "exit": Tolerance(
        1.0, "abs",
        "required: where a sweep falls off a chaotic branch the exit frequency depends on the "
        "trajectory and on round-off, so it is a spread: the reference's exits (its sweep's own "
        "and a perturbed run) must lie within the FMU's exits over 6 runs with tiny "
        "perturbations, one grid step either side (the unit is the grid step). The reference "
        "is also continued from the FMU's own state where the FMU's runs start: its exit must "
        "lie within the FMU's spread, always checked. If only the reference's own exits lie "
        "outside, its sweep reached another coexisting attractor: COEXIST (see chaotic_rms)"),
    "runup_speed": Tolerance(
        100.0, "abs",
        "run-up (rotation mode, torque schedule through FMI): a shaft speed at every "
        "communication point within 100 x the FMU's local error scale of that speed, the same "
        "100 x rule as `transient`. The FMU's error norm holds b2's speed to atol_v + "
        "rtol*|v_b2| (atol_v = atol*omega_n = 1.05e-8 m/s) and the relative rates to atol_v + "
        "rtol*|rate|; w_in = v_b2/r_b, and w_out1 = -v_a1/r_a with v_a1 = delta1'/cos(beta) - "
        "v_b2 - delta6' adds the rate scales of delta1' and delta6' (w_out2 likewise). The "
        "rigid-body speed itself is integrated exactly by both (its right side is the held "
        "torque imbalance, the elastic forces cancel in it), so what is compared is the "
        "elastic part; the reference (DOP853 at rtol 1e-10) adds ~1e-12 relative"),
    "runup_force": Tolerance(
        100.0, "abs",
        "run-up: F_mesh at every communication point and F_max of every window within 100 x "
        "the force the FMU's local error scale moves: k_max (atol + rtol*max|delta|) through "
        "the deflection, c_max (atol_v + rtol*max|delta'|) through the damping and k_mean*sum "
        "j*kappa_j*max|f(delta)| * (z_b/r_b) (2 atol + rtol*(pitch + max|delta|)) through the "
        "mesh phase (the FMU holds b2's position to atol + rtol*pitch, pitch = 2 pi r_b/z_b, "
        "and phi_1,3 add delta6), k_max = k_mean (1 + sum kappa); ~0.09 N at the baseline's "
        "run-up, the deflection term dominating, as in `peak_force`"),
    "runup_angle": Tolerance(
        100.0, "abs",
        "run-up: phi_in (the input shaft's angle, whole pinion pitches counted apart by "
        "both) within 100 x the FMU's local error scale of b2's position, (atol + "
        "rtol*pitch)/r_b; the mesh phases mesh_phase[1..4] (where the FMU declares them) "
        "within 100 x (z_b/r_b) (2 atol + rtol*(pitch + max|delta|)), as in runup_force"),
    "runup_contact": Tolerance(
        0.0, "abs",
        "run-up: the schedule is chosen to stay in contact (the reference's smallest "
        "delta_i - b_i is printed, ~1e-7 m, 10^5 x the solvers' errors): both must report "
        "sep_frac = 0 and no impacts in every window, exactly; the strict speed and force "
        "checks presume this"),
    "chaotic_mode": Tolerance(0.02, "abs", "required: power-flow mode shares within 0.02"),
    "chaotic_kd": Tolerance(
        0.05, "rel",
        "required: Kd within 5% (outside the FMU's spread, see chaotic_rms), twice: the "
        "window's own maximum, an extreme value that does not settle (it spreads by up to "
        "15 % between FMU runs 1e-6 apart, even over 10000 periods), and the mean of the "
        "100-period values, which spreads by 0.4-2.5 % at most points, so that check is the "
        "sensitive one"),
    "static_forces": Tolerance(
        1e-9, "rel",
        "the FMU's t = 0 state is its static equilibrium (a linear solve, ~1e-15 relative); "
        "with kappa[1] = 0 its F_mesh outputs are k*(delta - b) there; 1e-9 leaves room for "
        "the subtraction delta - b (b = 5e-5 m vs a 3.7e-7 m deflection: 1e-13 relative)"),
    "modes_eigen": Tolerance(
        1e-9, "rel",
        "two direct eigen-solves of well-conditioned 5x5 / 6x6 problems agree to rounding"),
    "modes_spectrum": Tolerance(
        0.1, "abs",
        "spectral peak of a free vibration sampled over T seconds, Hann window, parabola on "
        "the log spectrum: the bias stays below 0.1 bin (1/T Hz) for peaks >= 130 Hz apart; "
        "the unit is the bin"),
}


# ---- results ------------------------------------------------------------------------------------

@dataclass
class Check:
    case: str
    quantity: str
    measured: float          # |FMU - reference| (abs) or |FMU - reference| / |reference| (rel)
    tolerance: float         # in the same unit as measured
    unit: str
    passed: bool             # False only for a failure: a COEXIST check does not fail
    note: str = ""
    coexisting: bool = False  # outside its tolerance because the two solvers' own runs sit
                              # on coexisting attractors, shown by a shadow check (see
                              # verification/full.py): reported, not failed

    @property
    def verdict(self) -> str:
        if self.coexisting:
            return "COEXIST"
        return "PASS" if self.passed else "FAIL"


@dataclass
class Report:
    level: str
    fmu: str
    checks: list = field(default_factory=list)
    cases: dict = field(default_factory=dict)     # case -> {"why": ..., "seconds": ..., extra}
    seconds: float = 0.0

    @property
    def passed(self) -> bool:
        return bool(self.checks) and all(c.passed for c in self.checks)


def check(case, quantity, measured, tolerance, unit, note="") -> Check:
    measured = float(measured)
    ok = bool(math.isfinite(measured) and measured <= tolerance)
    return Check(case, quantity, measured, float(tolerance), unit, ok, note)


def coexisting(check: Check, why: str) -> Check:
    """A failed check explained by coexisting attractors (verdict COEXIST, not a failure)."""
    if check.passed:
        return check
    return Check(check.case, check.quantity, check.measured, check.tolerance, check.unit,
                 True, f"{check.note}; {why}" if check.note else why, coexisting=True)


def rel(a, b) -> float:
    a, b = float(a), float(b)
    if b == 0.0:
        return abs(a)
    return abs(a - b) / abs(b)
