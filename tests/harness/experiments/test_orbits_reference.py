"""The FMU's periodic orbits against the reference solver's, found independently.

The FMU's side shoots through FMI with finite-difference monodromies (harness/experiments/
orbits.py); the reference shoots with its own integrator and variational equations
(harness/reference/orbits.py), sharing no code. Only the first guess is shared: the
reference's orbit, moved by 1e-3, starts the FMU's Newton, which then converges on the FMU's
own map.
Three frequencies: 550 Hz (in contact), 1200 Hz, and 1745 Hz, 3.9 Hz below the fold at
1748.88 Hz where the forward branch ends (both sides find it there), with contact loss on
meshes 1 and 3 in every period. Agreement to 1e-5: the state in units of b_c (positions) and
b_c*omega_n (rates), the multipliers absolutely. The budget: the FMU's orbits run at rtol
1e-10 and its central differences carry ~1e-7 near contact boundaries (module docstring of
experiments/orbits/); the reference is exact to ~1e-10 (its test).
"""
from __future__ import annotations

import numpy as np
import pytest

from harness import reference
from harness.experiments.orbits import frequency_parameter, periodic_orbit, shooting_map

TOL = 1e-5
FREQUENCIES = (550.0, 1200.0, 1745.0)


def _pairs(a: np.ndarray, b: np.ndarray) -> float:
    """The largest distance between two multiplier sets matched one to one (greedy nearest)."""
    b = list(b)
    worst = 0.0
    for m in sorted(a, key=abs, reverse=True):
        k = int(np.argmin([abs(m - x) for x in b]))
        worst = max(worst, abs(m - b.pop(k)))
    return worst


def test_the_reference_finds_the_same_orbits_and_multipliers(fmu_path):
    params = {**reference.BASELINE}
    refs = {}
    branch = reference.follow_branch(params, None, [550.0, 800.0, 1000.0, 1200.0, 1400.0,
                                                    1600.0, 1700.0, 1730.0, 1740.0, 1745.0],
                                     stop_unstable=False, min_step=0.5)
    for orbit in branch.orbits:
        refs[round(orbit.f_mesh, 6)] = orbit
    with shooting_map(fmu_path, {"phi0[3]": 0.0}, frequency_parameter(500.0, 1800.0)) as smap:
        scale = smap.scale
        for f in FREQUENCIES:
            ref = refs[f]
            # the FMU's own Newton, from the reference orbit moved by 1e-3 (in units of
            # b_c and b_c*omega_n): it must come back to within TOL of it on its own map
            start = np.asarray(ref.x) / scale + 1e-3
            fmu = periodic_orbit(smap, f, start)
            assert fmu.iterations >= 1 and fmu.residuals[0] > 1e-4
            gap = np.max(np.abs(fmu.state - np.asarray(ref.x)) / scale)
            assert gap < TOL, (f, gap)
            assert _pairs(fmu.multipliers, np.asarray(ref.multipliers)) < TOL, \
                (f, fmu.multipliers, ref.multipliers)
            assert fmu.stable == ref.stable
    assert refs[1745.0].events, "the orbit near the fold loses contact"
