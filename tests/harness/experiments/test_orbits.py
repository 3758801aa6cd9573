"""Periodic orbits and their stability through the FMU (harness/analysis/floquet.py,
experiments/orbits/, output/orbits_files.py and orbits_plots.py, cli/orbits.py).

Pure: the multipliers' test functions change sign at exactly their bifurcation, Hermite
extremes, gaps, the Illinois root. Through the FMU: a restart by FMU state is a fresh start
(bitwise, as fmi2Reset); with kappa = 0 in contact the multipliers are exp(lambda_k T) of the
linear system's eigenvalues (the reference solver's reduced matrices) to 1e-8, which needs
tight tolerances and a difference step inside the contact set; Newton converges
quadratically on a separating orbit away from grazing; on 1400-1800 Hz the period-1 branch's
bifurcations (grazing, fold, period doubling), the stable branch against the settled sweep
points (RMS 1e-6, Kd to verify's peak tolerance) and every jump out of a periodic sweep point
within one grid step of a bifurcation; the load continuation keeps Kd (homogeneity); the CLI.
Slow: the whole default range with the period-2 branches against both default sweeps.
"""
from __future__ import annotations

import json
import math
import pickle
from dataclasses import FrozenInstanceError, replace

import numpy as np
import pytest

import harness
from harness import cli, fmi
from harness import reference as ref
from harness.analysis import floquet
from harness.analysis import poincare as pc
from harness.experiments import homogeneity as hg
from harness.experiments import orbits as ob
from harness.output.orbits_files import orbits_document, sweep_jumps
from harness.protocol import B_C, protocol_set
from harness.verification.tolerances import TOLERANCES, fmu_scale
from tests.paths import DATA

PROTOCOL = protocol_set()
SWEEP_RTOL, SWEEP_ATOL = 1e-8, 1e-12        # the FMU's defaults, which the sweeps run at
COARSE = (1400.0, 1800.0)                   # a sub-range with a grazing, a fold, a PD


# ---- pure -----------------------------------------------------------------------------------

def _monodromy(*blocks) -> np.ndarray:
    """Block-diagonal 10 x 10: real multipliers and (r, angle) pairs, the rest 0.3."""
    m = np.eye(10) * 0.3
    k = 0
    for b in blocks:
        if isinstance(b, tuple):
            r, a = b
            m[k:k + 2, k:k + 2] = r * np.array([[math.cos(a), -math.sin(a)],
                                                [math.sin(a), math.cos(a)]])
            k += 2
        else:
            m[k, k] = b
            k += 1
    return m


@pytest.mark.parametrize("before, after, kind", [
    ((0.95,), (1.05,), "fold"),
    ((-0.95,), (-1.05,), "period_doubling"),
    (((0.95, 1.2),), ((1.05, 1.2),), "neimark_sacker"),
])
def test_each_test_function_changes_sign_at_its_own_bifurcation(before, after, kind):
    a = floquet.multipliers(_monodromy(*before, 0.5))
    b = floquet.multipliers(_monodromy(*after, 0.5))
    assert floquet.crossings(floquet.tests(a), floquet.tests(b)) == [kind]
    assert floquet.stable(a) and not floquet.stable(b)
    assert np.all(np.diff(np.abs(a)) <= 0)             # largest modulus first
    crit = floquet.critical_multiplier(b, kind)
    assert abs(abs(crit) - 1.05) < 1e-12


def test_neimark_sacker_tells_a_torus_from_a_neutral_saddle():
    torus = floquet.multipliers(_monodromy((1.0, 0.7)))
    saddle = floquet.multipliers(_monodromy(2.0, 0.5))   # real pair with mu_i mu_j = 1
    assert floquet.neimark_sacker_pair(torus)
    assert not floquet.neimark_sacker_pair(saddle)


def test_hermite_extremes_and_the_gaps_of_a_sampled_orbit():
    t = np.linspace(0.0, 1.0, 21)                       # 20 steps per period, as the orbits
    y = 1e-6 * np.sin(2 * np.pi * t + 0.3)[:, None]
    dy = 2e-6 * np.pi * np.cos(2 * np.pi * t + 0.3)[:, None]
    lo, hi = floquet.hermite_extrema(t, y, dy)
    assert lo[0] == pytest.approx(-1e-6, rel=2e-5) and hi[0] == pytest.approx(1e-6, rel=2e-5)
    b = np.array([5e-5] * 4)
    d_min = np.array([5.02e-5, 4.99e-5, -5.01e-5, 1e-6])
    d_max = np.array([5.1e-5, 5.2e-5, 5.2e-5, 2e-6])
    gap = floquet.min_gap(d_min, d_max, b)
    assert gap == pytest.approx([2e-7, -1e-7, -5e-5, -4.9e-5], abs=1e-15)
    g = floquet.grazing_tests(d_min, d_max, b)
    assert g["back"][2] < 0 < g["back"][1]              # mesh 3 reaches the back flank
    distance, crossing = floquet.boundary_distance(d_min, d_max, b)
    assert crossing and distance == pytest.approx(1e-7, rel=1e-9)
    assert floquet.boundary_distance(d_min[:1], d_max[:1], b[:1]) == (pytest.approx(2e-7),
                                                                      False)


def test_illinois_brackets_a_root_to_the_asked_width():
    calls = []

    def f(x):
        calls.append(x)
        return math.tanh(5 * (x - 0.3141))
    x, _ = floquet.illinois(f, 0.0, 1.0, f(0.0), f(1.0), lambda a, b: abs(a - b) < 1e-9)
    assert x == pytest.approx(0.3141, abs=1e-9) and len(calls) < 30


# ---- the map through FMI --------------------------------------------------------------------

def test_a_restart_by_fmu_state_is_a_fresh_start_as_fmi2reset(fmu_path):
    """The map's restart (fmi2SetFMUstate of the initialization-mode state) gives bitwise
    what a new instance gives, and fmi2Reset too; neither depends on what ran before."""
    par = ob.frequency_parameter(1500.0, 1500.0)
    with ob.shooting_map(fmu_path, PROTOCOL, par) as smap:
        x = smap.settled(1500.0, 200)
        first = smap.run(x, 1500.0, 1, stats=True)
        smap.run(x + 0.01, 1650.0, 2)                   # something else in between
        again = smap.run(x, 1500.0, 1, stats=True)
    values = ob.map_values(PROTOCOL)
    fresh_values = {**values, "f_mesh": 1500.0,
                    **dict(zip(ob.START_NAMES, (x * smap.scale).tolist()))}
    with fmi.instance(fmu_path, fresh_values) as inst:
        fmi.do_step(inst, 1 / 1500.0)
        fresh = fmi.get_values(inst, list(ob.X_NAMES) + list(ob.ORBIT_STATS))
    with ob.shooting_map(fmu_path, PROTOCOL, par, ob.OrbitSettings(restart="reset")) as smap:
        smap.run(x + 0.01, 1650.0, 2)
        reset = smap.run(x, 1500.0, 1, stats=True)
    want = np.array([fresh[n] for n in ob.X_NAMES]) / smap.scale
    for ev in (first, again, reset):
        assert np.array_equal(ev.y, want)
        assert all(ev.stats[n] == fresh[n] for n in ob.ORBIT_STATS)


def _linear_multipliers(values, f: float, n: int) -> np.ndarray:
    """exp(lambda_k n T) of the linear train (all meshes in contact, mean stiffness): the
    eigenvalues of the reference solver's reduced equations in (delta1..4, delta6), written
    again from docs/model.md and sharing no code with the FMU."""
    model = ref.reduce(ref.resolve_params({k: v for k, v in values.items()
                                           if k in ref.BASELINE}), ref.resolve_inputs())
    c = model.E.T @ (model.damping[:, None] * model.E)
    a = np.block([[np.zeros((5, 5)), np.eye(5)],
                  [-np.linalg.solve(model.M, model.K), -np.linalg.solve(model.M, c)]])
    return np.exp(np.linalg.eigvals(a) * n / f)


def _worst(mu, want) -> float:
    return max(float(np.min(np.abs(np.asarray(mu) - w))) for w in want)


LINEAR = {**PROTOCOL, "kappa[1]": 0.0}
TIGHT = ob.OrbitSettings(rtol=1e-13, atol=1e-18)


@pytest.mark.parametrize("f, n", [(550.0, 1), (1650.0, 1), (1000.0, 2)])
def test_linear_train_multipliers_are_the_exponentials_of_its_eigenvalues(fmu_path, f, n):
    with ob.shooting_map(fmu_path, LINEAR, ob.frequency_parameter(f, f), TIGHT) as smap:
        orbit = ob.periodic_orbit(smap, f, smap.settled(f, 0), n)
    assert not orbit.crossing and orbit.stats["sep_frac[1]"] == 0.0
    assert _worst(orbit.multipliers, _linear_multipliers(LINEAR, f, n)) < 1e-8


def test_the_linear_check_by_the_variational_equations_and_by_differences(fmu_path):
    """The FMU's variational equations give exp(lambda T) to 1e-8 already at the orbit
    tolerances (measured 2e-9). Differences through the FMU, kept as the check, need tight
    tolerances for that (rtol 1e-13, atol 1e-18) and a step inside the contact set, 0.1 of
    the distance to the nearest contact boundary (0.0073 b_c: 7.3e-4): their error is the
    map's noise over the step, at the orbit tolerances (1e-10, 1e-15 m) ~6e-7, at the FMU's
    defaults ~6e-4; a step of 1e-2 taken both ways opens mesh 1 (its static penetration is
    0.0073 b_c): the map is not affine across that, the error ~6e-2."""
    f = 550.0
    want = _linear_multipliers(LINEAR, f, 1)
    with ob.shooting_map(fmu_path, LINEAR, ob.frequency_parameter(f, f)) as smap:
        orbit = ob.periodic_orbit(smap, f, smap.settled(f, 0), 1)
    assert _worst(orbit.multipliers, want) < 1e-8
    errors = {}
    for label, settings in (("tight", TIGHT), ("orbit", ob.OrbitSettings()),
                            ("default", ob.OrbitSettings(rtol=1e-8, atol=1e-12))):
        settings = replace(settings, monodromy="differences")
        with ob.shooting_map(fmu_path, LINEAR, ob.frequency_parameter(f, f), settings) as smap:
            orbit = ob.periodic_orbit(smap, f, smap.settled(f, 0), 1)
            errors[label] = _worst(orbit.multipliers, want)
            if label == "tight":
                assert smap.fd_plan((orbit.boundary, orbit.crossing)) == \
                    (pytest.approx(0.1 * orbit.boundary), False)
                assert orbit.boundary == pytest.approx(0.0073, abs=5e-4)
                h = 1e-2
                m = np.empty((10, 10))
                for j in range(10):
                    up, down = orbit.x.copy(), orbit.x.copy()
                    up[j] += h
                    down[j] -= h
                    m[:, j] = (smap.run(up, f, 1).y - smap.run(down, f, 1).y) / (2 * h)
                errors["across"] = _worst(np.linalg.eigvals(m), want)
    assert errors["tight"] < 1e-8
    assert 1e-8 < errors["orbit"] < 1e-5
    assert errors["default"] > 1e-5
    assert errors["across"] > 1e-3


def test_the_variational_monodromy_is_the_derivative_of_the_map(coarse, fmu_path):
    """On a separating orbit (meshes 1 and 3 open, crossings each period) and on one in
    contact, the FMU's monodromy and f_mesh derivative (in x per unit of the parameter's
    scale, 100 Hz) equal central differences of the map: at rtol 1e-13, atol 1e-18 the map's
    noise is ~1e-13 of x, over steps of 1e-6 of x and of the scale that is 1e-7, and the
    truncation error h^2 of the differences ~1e-12 this far (1e-3 of x) from a grazing; so
    1e-6, ten times the noise. The saltation matrix of a crossing is the identity."""
    result, _ = coarse
    points = result.branches[0].points
    separating = min((p for p in points if p.crossing and p.boundary > 1e-3),
                     key=lambda p: abs(p.f_mesh - 1600.0))
    contact = min((p for p in points if not p.crossing), key=lambda p: abs(p.f_mesh - 1500.0))
    par = ob.frequency_parameter(*COARSE)
    for point in (separating, contact):
        with ob.shooting_map(fmu_path, PROTOCOL, par, TIGHT) as smap:
            ev = smap.run(point.x, point.lam, 1, monodromy=True)
            h = 1e-6
            fd = np.empty((10, 10))
            for j in range(10):
                up, down = point.x.copy(), point.x.copy()
                up[j] += h
                down[j] -= h
                fd[:, j] = (smap.run(up, point.lam, 1).y - smap.run(down, point.lam, 1).y) / (2 * h)
            dlam = h * par.scale
            fd_p = (smap.run(point.x, point.lam + dlam, 1).y
                    - smap.run(point.x, point.lam - dlam, 1).y) / (2 * h)
        assert np.abs(ev.m - fd).max() < 1e-6, point.f_mesh
        assert np.abs(ev.p - fd_p).max() < 1e-6, point.f_mesh


# ---- the coarse branch ------------------------------------------------------------------------

@pytest.fixture(scope="module")
def coarse(fmu_path):
    """The period-1 branch over 1400-1800 Hz and both sweeps over the same grid."""
    result = ob.orbits(fmu_path, values=PROTOCOL, parameter=ob.frequency_parameter(*COARSE),
                       max_period=1)
    rows = harness.sweep(fmu_path, direction="both", fmin=COARSE[0], fmax=COARSE[1],
                         settings=PROTOCOL)
    return result, rows


def test_the_coarse_branch_grazes_folds_and_doubles_where_located(coarse):
    """Stable in contact from 1400 Hz, meshes 1 and 3 open at ~1739.8 Hz (grazing), the
    branch turns at ~1748.9 Hz (fold, multiplier +1) and comes back unstable, with a period
    doubling (multiplier -1) at ~1626.3 Hz; each located to 0.01 Hz."""
    result, _ = coarse
    branch = result.branches[0]
    assert branch.points[0].stable and branch.points[0].f_mesh == COARSE[0]
    kinds = {(b.kind, b.mesh) for b in result.bifurcations}
    assert {("grazing", 1), ("grazing", 3), ("fold", None),
            ("period_doubling", None)} <= kinds
    for bif in result.bifurcations:
        lo, hi = bif.bracket
        assert hi - lo <= 0.01 + 1e-9
        if bif.kind == "fold":
            assert abs(bif.multiplier - 1) < 0.01 and 1748 < bif.f_mesh < 1750
        if bif.kind == "period_doubling":
            assert abs(bif.multiplier + 1) < 1e-3 and 1620 < bif.f_mesh < 1630
        if bif.kind == "grazing":
            assert 1735 < bif.f_mesh < 1745 and abs(bif.point.min_gap[bif.mesh - 1]) < 1e-10
    stable = [p.stable for p in branch.points]
    assert stable.index(False) > 30                    # stable up to the fold, then not
    newton_tol = max(1e-9, 100 * ob.ORBIT_ATOL / B_C)     # OrbitSettings.newton_tol
    for p in branch.points:
        assert p.residual <= newton_tol and p.iterations <= ob.OrbitSettings().accept_iterations


def _peak_tolerance(sweep_row) -> float:
    """verify's peak_force rule at the sweep's tolerances: max(1e-5, k_max 100 (atol + rtol
    max|delta|) / F_max) (harness/verification/tolerances.py)."""
    k_max = 5e8 * (1 + 0.2)
    scale = max(float(sweep_row[f"rms_u{i}"]) for i in range(1, 5))
    f_nom = 100.0 / (4 * 0.1 * math.cos(math.radians(15.0)))
    f_max = float(sweep_row["Kd1"]) * f_nom
    return max(1e-5, k_max * TOLERANCES["peak_force"].value
               * fmu_scale(SWEEP_RTOL, SWEEP_ATOL, scale) / f_max)


def _compare_settled(rows, doc, period: int, left: float = 1e-7) -> tuple[int, list]:
    """Every sweep row settled with `period` is a point of a period-`period` branch
    (floquet.matching_point) with the sweep's statistics: RMS of x1..x7 to 1e-6 relative, Kd
    to verify's peak tolerance. Settled: the transient left in the sweep's window, estimated
    from its Poincaré returns (analysis/poincare.py return_error e over the last 20 periods)
    and the orbit's largest multiplier r (of its map over `period` periods) as e r / (1 - r)
    for a stable orbit, is below `left` of x (next to a fold, r -> 1, a sweep point that
    looks settled still drifts).
    Returns (rows compared, [(direction, f_mesh, branch) of those whose orbit is unstable]):
    a sweep stays on an orbit for a while after it has lost stability."""
    compared, unstable = 0, []
    for r in rows:
        if int(r["period"]) != period:
            continue
        f = float(r["f_mesh"])
        found = floquet.matching_point(r, doc["branches"], period)
        assert found is not None, f"{r['direction']} {f:g} Hz: on no period-{period} branch"
        branch, p = found
        radius = max(abs(complex(*m)) for m in p["multipliers"])
        error = pc.return_error(np.asarray(r["poincare"]) / B_C, period)
        if error * (radius / (1 - radius) if radius < 1 else 1.0) > left:
            continue
        for i in range(1, 8):
            assert p["x_rms"][i - 1] == pytest.approx(float(r[f"x_rms{i}"]), rel=1e-6), \
                (r["direction"], f, i)
        tol = _peak_tolerance(r)
        for i in range(1, 5):
            assert p["Kd"][i - 1] == pytest.approx(float(r[f"Kd{i}"]), rel=tol), \
                (r["direction"], f, i)
        if not p["stable"]:
            unstable.append((r["direction"], f, branch))
        compared += 1
    return compared, unstable


def test_the_stable_branch_is_what_the_sweeps_settle_on(coarse):
    result, rows = coarse
    compared, unstable = _compare_settled(rows, orbits_document(result), 1)
    assert compared >= 30 and unstable == []


def test_every_jump_out_of_a_periodic_sweep_point_is_next_to_a_bifurcation(coarse):
    result, rows = coarse
    doc = orbits_document(result)
    found = sweep_jumps(rows, doc)
    forward = [j for j in found if j["direction"] == "forward"]
    assert [(j["f_from"], j["f_to"]) for j in forward] == [(1740.0, 1750.0)]
    checked = [j for j in found if j["from_period"] >= 1]
    assert checked and all(j["explained"] for j in checked)
    kinds = {doc["bifurcations"][k]["kind"] for k in forward[0]["bifurcations"]}
    assert kinds == {"grazing", "fold"}


def test_newton_converges_quadratically_away_from_grazing(coarse, fmu_path):
    """Newton's method (the exact monodromy of every iterate, docs/model.md §5.6) on the
    unstable separating orbit at ~1600 Hz (meshes 1 and 3 open 0.5 um deep, the back flanks
    0.2 um away): from 5e-3 off, each residual is at most C times the square of the one
    before (measured C ~ 30) and the convergence order log(r2/r1) / log(r1/r0) reaches 2
    (measured 6e-3, 6e-4, 1.2e-5, 4e-9, 7e-14: orders 1.7, 2.0) until the map's noise."""
    result, _ = coarse
    target = min((p for p in result.branches[0].points if not p.stable and p.crossing),
                 key=lambda p: abs(p.f_mesh - 1600.0))
    assert target.boundary > 1e-3 and target.min_gap[0] < -4e-7
    rng = np.random.default_rng(3)
    start = target.x + 5e-3 * rng.uniform(-1, 1, 10)
    par = ob.frequency_parameter(*COARSE)
    with ob.shooting_map(fmu_path, PROTOCOL, par) as smap:
        orbit = ob.periodic_orbit(smap, target.lam, start, 1)
    r = orbit.residuals
    assert np.abs(orbit.x - target.x).max() < 1e-7
    assert len(r) >= 3 and r[-1] < 1e-9
    steps = [(a, b) for a, b in zip(r, r[1:]) if a > 1e-8]
    assert len(steps) >= 2
    assert all(b <= 100.0 * a * a for a, b in steps), r
    orders = [math.log(c / b) / math.log(b / a) for a, b, c in zip(r, r[1:], r[2:])
              if c > 1e-10]
    assert max(orders) > 1.8, (r, orders)


def test_the_load_continuation_keeps_kd_and_the_multipliers(fmu_path):
    """In contact the equations in delta - b are homogeneous in the torques (docs/model.md
    §6.4): along the load at 1000 Hz Kd and the multipliers stay, x_rms moves."""
    par = ob.Parameter("load", 50.0, 150.0, 25.0, f_mesh=1000.0)
    result = ob.orbits(fmu_path, values=PROTOCOL, parameter=par)
    points = result.branches[0].points
    assert [p.lam for p in points] == pytest.approx([50, 75, 100, 125, 150])
    for p in points[1:]:
        assert p.Kd == pytest.approx(points[0].Kd, rel=1e-6)
        assert np.abs(p.multipliers - points[0].multipliers).max() < 1e-5
    assert points[-1].x_rms[0] > points[0].x_rms[0]
    assert not result.bifurcations


@pytest.mark.parametrize("case", [
    {"tau_in": 400.0, "tau_load1": 200.0, "tau_load2": 200.0},     # load x4
    {f"b[{i}]": 1.2e-4 for i in range(1, 5)},                       # backlash +0.07 mm
])
def test_a_load_or_backlash_case_derived_from_the_baseline_is_its_trace(coarse, fmu_path,
                                                                        case):
    """experiments/homogeneity.py against a trace of the case itself over 1400-1800 Hz: the
    same bifurcations to 1e-4 Hz (the two computations differ only by the integrator's
    absolute tolerance, which does not scale; located to 0.01 Hz), the same multipliers to
    1e-6 and x_rms to 1e-8 relative (measured 3e-7 and 8e-10), the orbit states to 1e-7 of
    x; and no back flank is reached, so the derivation holds."""
    result, _ = coarse
    full = lambda v: {**ob.map_values(PROTOCOL), "tau_in": 100.0, "tau_load1": 50.0,  # noqa
                      "tau_load2": 50.0, **{f"b[{i}]": 5e-5 for i in range(1, 5)}, **v}
    scaling = hg.scaling(full({}), full(case))
    assert scaling is not None
    derived = hg.derive(result, scaling, {**PROTOCOL, **case})
    assert hg.holds(result, derived) == (True, "")
    traced = ob.orbits(fmu_path, values={**PROTOCOL, **case},
                       parameter=ob.frequency_parameter(*COARSE), max_period=1)
    assert [(b.kind, b.mesh) for b in derived.bifurcations] == \
        [(b.kind, b.mesh) for b in traced.bifurcations]
    for a, b in zip(derived.bifurcations, traced.bifurcations):
        assert abs(a.f_mesh - b.f_mesh) < 1e-4
    pairs = [(p, q) for p in derived.branches[0].points for q in traced.branches[0].points
             if abs(p.lam - q.lam) < 1e-9 and np.abs(p.x - q.x).max() < 1e-5]
    assert len(pairs) >= 30
    for p, q in pairs:
        assert np.abs(p.x - q.x).max() < 1e-7
        assert max(np.min(np.abs(q.multipliers - m)) for m in p.multipliers) < 1e-6
        assert np.abs(p.x_rms / q.x_rms - 1).max() < 1e-8
        assert p.Kd == pytest.approx(q.Kd, rel=1e-7)


def test_a_derivation_that_reaches_a_back_flank_is_refused(coarse):
    """Scaled three times past the point where the deepest separating orbit (0.5 um open at
    ~1750 Hz) would reach the back flank (y = delta - b < -2b), the map no longer holds there,
    and holds() says where."""
    result, _ = coarse
    deepest = min(float((p.d_min - p.backlash).min()) for p in result.branches[0].points)
    assert deepest < 0
    derived = hg.derive(result, hg.Scaling(0.0, 3 * 2 * 5e-5 / -deepest, 5e-5), PROTOCOL)
    ok, why = hg.holds(result, derived)
    assert not ok and "back flank" in why and "derived" in why


def test_the_traced_and_the_derived_results_are_frozen(coarse):
    """An OrbitsResult is made once its branches are traced (or mapped): its branches,
    points and bifurcations are tuples, its maps read-only, and it pickles (it crosses the
    process pool in reproduce) to an equal result."""
    result, _ = coarse
    derived = hg.derive(result, hg.Scaling(0.0, 2.0, 5e-5), PROTOCOL)
    for r in (result, derived):
        branch = r.branches[0]
        assert isinstance(r.branches, tuple) and isinstance(branch.points, tuple)
        assert isinstance(r.bifurcations, tuple)
        with pytest.raises(FrozenInstanceError):
            branch.end = "changed"
        with pytest.raises(FrozenInstanceError):
            r.seconds = 0.0
        with pytest.raises(TypeError):
            r.values["f_mesh"] = 1.0
        with pytest.raises(TypeError):
            r.counts["newton"] = 0
        back = pickle.loads(pickle.dumps(r))
        assert back.values == r.values and back.counts == r.counts
        assert [b.end for b in back.branches] == [b.end for b in r.branches]
    assert derived.derived == ob.Derivation(0.0, 2.0)
    with pytest.raises(FrozenInstanceError):
        derived.derived.load_factor = 1.0
    assert orbits_document(derived)["derived"] == {"shift_m": 0.0, "load_factor": 2.0}


# ---- against the orbits of a800ec2 (differences and a sampled run) --------------------------

TODAY = json.loads((DATA / "orbits_a800ec2.json").read_text())


@pytest.fixture(scope="module")
def quick_branch(fmu_path):
    """The baseline's period-1 branch on the quick grid (200-3000 Hz, 50 Hz steps)."""
    return ob.orbits(fmu_path, values=PROTOCOL, parameter=ob.frequency_parameter(200, 3000, 50),
                     max_period=1)


def test_the_bifurcations_are_those_of_a800ec2(quick_branch):
    """The same 18 bifurcations of the period-1 branch, kind and mesh, in the same order; each
    within the 0.01 Hz it is located to of a800ec2's (folds to 2e-5 Hz, period doublings to
    1.3e-3 Hz measured). A grazing is where the orbit's smallest delta_i reaches b_i; a800ec2
    took that smallest value from a Hermite fit of 20 samples a period, which misses the true
    minimum a little, so its grazings lie up to 0.0114 Hz off (1739.776 against 1739.765 Hz);
    with 80 samples a period its own method agrees with the window extremes u_min
    (docs/model.md §5.5) to 9e-4 Hz."""
    got = [(b.kind, b.mesh, b.f_mesh) for b in quick_branch.bifurcations]
    for key in ("bifurcations", "bifurcations_80_samples"):
        assert [(b["kind"], b["mesh"]) for b in TODAY[key]] == [g[:2] for g in got]
    for g, then, sampled in zip(got, TODAY["bifurcations"], TODAY["bifurcations_80_samples"]):
        if g[0] == "grazing":
            assert abs(g[2] - sampled["f_mesh"]) < 0.01, (g, sampled)
            assert abs(then["f_mesh"] - g[2]) < 0.0115, (g, then)
        else:
            assert abs(g[2] - then["f_mesh"]) < 0.01, (g, then)


def test_the_multipliers_are_those_of_a800ec2_within_its_own_error(quick_branch, fmu_path):
    """At a800ec2's orbits in contact on the quick grid, the multipliers agree with its to
    1e-6 from 500 Hz up. Its differences (forward, 0.1 of the distance to the nearest contact
    boundary, at the orbit tolerances) carry the map's noise over their step, which grows
    with the steps a period takes: against differences at rtol 1e-13 they are off by 6e-7 at
    550 Hz and 1.4e-6 at 200 Hz, where the variational equations are within 1e-8 of those;
    so below 500 Hz the bound is a800ec2's own error, 1.5e-6."""
    points = quick_branch.branches[0].points
    compared = 0
    for q in TODAY["contact_points"]:
        state = np.array(q["state"])
        match = [p for p in points if abs(p.f_mesh - q["f_mesh"]) < 1e-9
                 and np.abs(p.state - state).max() < 1e-9]
        if not match:
            continue                       # a grid point the adaptive steps passed by
        then = np.array([complex(*m) for m in q["multipliers"]])
        worst = max(float(np.min(np.abs(match[0].multipliers - m))) for m in then)
        assert worst < (1e-6 if q["f_mesh"] >= 500 else 1.5e-6), (q["f_mesh"], worst)
        compared += 1
    assert compared >= 40
    f = 200.0
    with ob.shooting_map(fmu_path, PROTOCOL, ob.frequency_parameter(f, f)) as smap:
        exact = ob.periodic_orbit(smap, f, smap.settled(f, 200), 1).multipliers
    tight = replace(TIGHT, monodromy="differences")
    with ob.shooting_map(fmu_path, PROTOCOL, ob.frequency_parameter(f, f), tight) as smap:
        check = ob.periodic_orbit(smap, f, smap.settled(f, 200), 1).multipliers
    assert _worst(exact, check) < 1e-8
    with ob.shooting_map(fmu_path, PROTOCOL, ob.frequency_parameter(f, f),
                         ob.OrbitSettings(monodromy="differences")) as smap:
        then = ob.periodic_orbit(smap, f, smap.settled(f, 200), 1).multipliers
    assert _worst(then, check) > 1e-6              # a800ec2's method: its own error here


# ---- the command line ----------------------------------------------------------------------

def test_cli_writes_orbits_json_and_figures(fmu_path, tmp_path, capsys):
    out = tmp_path / "orbits"
    code = cli.main(["orbits", "--fmu", str(fmu_path), "--fmin", "540", "--fmax", "560",
                     "--period", "1", "--no-progress", "-o", str(out)])
    assert code == 0
    doc = json.loads((out / "orbits.json").read_text())
    assert (out / "orbits.png").is_file() and (out / "multipliers_branch0.png").is_file()
    (branch,) = doc["branches"]
    assert branch["id"] == 0 and branch["period"] == 1 and branch["parameter"] == "f_mesh"
    assert [p["f_mesh"] for p in branch["points"]] == [540.0, 550.0, 560.0]
    for p in branch["points"]:
        assert p["stable"] is True
        assert len(p["multipliers"]) == 10 and all(len(m) == 2 for m in p["multipliers"])
        assert len(p["Kd"]) == 4 and len(p["x_rms"]) == 7 and len(p["min_gap"]) == 4
        assert all(g > 0 for g in p["min_gap"])       # in contact throughout
        assert p["residual"] <= 2e-9 and p["newton_iterations"] >= 0
    assert doc["bifurcations"] == [] and doc["sweep_jumps"] == []
    assert "orbits.json" in capsys.readouterr().out


def test_cli_continues_in_a_parameter_at_a_fixed_frequency(fmu_path, tmp_path):
    out = tmp_path / "load"
    assert cli.main(["orbits", "--fmu", str(fmu_path), "--param", "load", "--from", "50",
                     "--to", "100", "--freq", "1000", "--steps", "2", "--no-figure",
                     "--no-progress", "-o", str(out)]) == 0
    doc = json.loads((out / "orbits.json").read_text())
    points = doc["branches"][0]["points"]
    assert doc["parameter"]["name"] == "load" and "sweep_jumps" not in doc
    assert [p["load"] for p in points] == [50.0, 75.0, 100.0]
    assert all(p["f_mesh"] == 1000.0 for p in points)


@pytest.mark.parametrize("args, words", [
    (["--period", "9"], "--period 9"),
    (["--period", "0"], "--period 0"),
    (["--fmin", "1800", "--fmax", "1400"], "--fmin 1800 > --fmax 1400"),
    (["--param", "no_such_thing", "--from", "1", "--to", "2", "--freq", "1000"],
     "no_such_thing"),
    (["--param", "kappa[1]", "--from", "0.1", "--to", "0.3"], "--freq"),
    (["--param", "f_mesh", "--from", "1", "--to", "2", "--freq", "1000"], "--fmin"),
    (["--param", "start_twist", "--from", "0", "--to", "1e-6", "--freq", "1000"],
     "start_twist"),
    (["--param", "kappa[1]", "--from", "0.1", "--to", "1.5", "--freq", "1000"],
     "out of range"),
    (["--freq", "1000"], "--param"),
    (["--set", "start_state=1"], "start_state"),
])
def test_cli_refuses_bad_options_in_one_line(fmu_path, tmp_path, capsys, args, words):
    code = cli.main(["orbits", "--fmu", str(fmu_path), *args, "-o", str(tmp_path / "x")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and words in err, err
    assert not (tmp_path / "x").exists()


# ---- the whole default range ------------------------------------------------------------------

@pytest.mark.slow
def test_the_default_range_explains_the_default_sweeps(fmu_path):
    """The period-1 branch over 200-3000 Hz and its period-doubled branches against both
    default sweeps: every settled period-1 and period-2 point is a branch point with the
    sweep's statistics, stable except just past a loss of stability (where the sweep lingers
    on the unstable orbit: the growth its multiplier gives over those points is what makes
    the sweep leave); every jump out of a settled periodic point lies within one grid step of
    a bifurcation of a branch of that period; a jump out of a non-periodic stretch whose last
    settled points lie past a loss of stability is explained by it, delayed."""
    result = ob.orbits(fmu_path, values=PROTOCOL, max_period=2)
    rows = harness.sweep(fmu_path, direction="both", settings=PROTOCOL, workers=2)
    doc = orbits_document(result, rows)
    compared, unstable = _compare_settled(rows, doc, 1)
    settled = sum(int(r["period"]) == 1 for r in rows)
    assert settled > 300 and compared >= 0.95 * settled
    for direction, f, branch in unstable:
        lost = [b for b in doc["bifurcations"] if b["branch"] == branch
                and b["kind"] != "grazing" and 0 < (f - b["f_mesh"]) * (
                    1 if direction == "forward" else -1) <= 40.0]
        assert lost, (direction, f)
    symmetric = [r for r in rows if abs(float(r["x_rms1"]) - float(r["x_rms3"])) < 1e-6]
    assert _compare_settled(symmetric, doc, 2)[0] >= 12
    checked = [j for j in doc["sweep_jumps"] if j["from_period"] >= 1]
    assert len(checked) >= 2 and all(j["explained"] for j in checked), checked
    delayed = [j for j in doc["sweep_jumps"] if j["delayed"]]
    assert any(j["direction"] == "forward" and j["f_to"] == 2710.0 for j in delayed)
    for j in delayed:
        assert j["delayed"]["bifurcations"] and j["delayed"]["log10_growth"] > 3


def test_with_a_transmission_error_a_load_case_is_not_derived_but_a_backlash_one_is():
    """docs/model.md §2.9: the error enters the meshes as d = delta - e, so b still drops out
    of d - b (a backlash shift maps), but e does not scale with the torques (a load factor
    does not)."""
    base = {"tau_in": 100.0, "tau_load1": 50.0, "tau_load2": 50.0, "ste[1]": 1e-6,
            **{f"b[{i}]": 5e-5 for i in range(1, 5)}}
    loaded = {**base, "tau_in": 400.0, "tau_load1": 200.0, "tau_load2": 200.0}
    wider = {**base, **{f"b[{i}]": 1.2e-4 for i in range(1, 5)}}
    assert hg.scaling(base, loaded) is None
    assert hg.scaling({**base, "ste[1]": 0.0}, {**loaded, "ste[1]": 0.0}).factor == 4.0
    shifted = hg.scaling(base, wider)
    assert shifted is not None and shifted.factor == 1.0
    assert shifted.shift == pytest.approx(7e-5)
