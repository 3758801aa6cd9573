"""Speed of the CrossGearTrain FMU, measured side by side in one run.

Prints:
  1. the baseline sweep of docs/model.md §6 (281 points, 200 + 100 mesh periods each, forward and
     backward) driven through fmpy with two doStep calls per point, one worker, through the
     native FMU and through the pythonfmu FMU;
  2. the same sweep on the compiled core called directly: the FMI overhead ratio, and the
     harness's own sweep (the continuation engine, harness/engine.py, with its 20 one-period
     Poincaré steps and statistics reads per point) beside the bare loop;
  3. scipy solve_ivp RK45 with a Python right-hand side of the same equations on a few
     points, against the core at the same rtol, each one's error measured against the core
     at rtol 1e-12: the speed-up at (at least) equal accuracy;
  4. instantiate + initialize of each FMU in a fresh process, warm and cold compile cache (the
     native FMU has no cache: the two are the same for it);
  5. the drivetrain co-simulation run-up under each master (fmpy, libcosim, ecos) with each
     gear build, compiled components, FMUs called on the calling thread
     (benchmarks/cosim_masters.py's runs; that script has the other combinations).

Run: python benchmarks/speed.py [--quick] [--no-cosim]
     (--quick: every 10th sweep point, and the 0.4 s "quick" scenario for section 5)
"""
from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from harness.build import build_fmu           # noqa: E402  (build tooling)
from harness import fmi                      # noqa: E402
from harness.experiments.sweep import sweep_direction   # noqa: E402
from tests.core_helpers import core_module, new_model   # noqa: E402
sys.path.insert(0, str(ROOT / "benchmarks"))
import cosim_masters                          # noqa: E402  (section 5's runs and tables)

SETTLE, RECORD = 200, 100
REPEAT = 5
GRID = np.arange(200.0, 3000.0 + 1e-9, 10.0)


def sweep_fmu(path, freqs):
    """Seconds of the sweep loop through fmpy in a ready instance, per mesh period;
    instantiation is a one-time cost, measured apart in section 4."""
    with fmi.instance(path, {"mesh_phase_source": 0, "f_mesh": float(freqs[0])}) as inst:
        t0 = time.perf_counter()
        for f in freqs:
            fmi.set_values(inst, {"f_mesh": float(f), "stats_reset": False})
            fmi.do_step(inst, SETTLE / f)
            fmi.set_values(inst, {"stats_reset": True})
            fmi.do_step(inst, RECORD / f)
            fmi.get_values(inst, ["rms_u[1]", "Kd[1]", "sep_frac[1]"])
        return time.perf_counter() - t0


def sweep_engine(path, freqs):
    """Seconds of the harness's sweep of one direction (experiments/sweep.py on the engine),
    instantiation included."""
    direction = "forward" if freqs[0] < freqs[-1] else "backward"
    t0 = time.perf_counter()
    sweep_direction(path, direction, list(map(float, freqs)), SETTLE, RECORD,
                    {"mesh_phase_source": 0})
    return time.perf_counter() - t0


def sweep_core(freqs):
    """Seconds of the same loop on the compiled core called directly."""
    L = core_module("layout")
    model = new_model(mesh_phase_source=0)
    model.set_input("f_mesh", float(freqs[0]))
    model.initialize()
    t0 = time.perf_counter()
    for f in freqs:
        model.set_input("f_mesh", float(f))
        model.do_step(model.S[L.S_T], SETTLE / f)
        model.reset_statistics()
        model.do_step(model.S[L.S_T], RECORD / f)
        model.outputs()
    return time.perf_counter() - t0


def timed(fn, *args):
    t0 = time.perf_counter()
    value = fn(*args)
    return time.perf_counter() - t0, value


# ---- scipy RK45 with a Python right-hand side: docs/model.md §2, prescribed phase, in contact ----
def python_rhs_factory(model):
    L = core_module("layout")
    C, U = model.C, model.U
    m = C[L.C_MASS:L.C_MASS + 6]
    cb, k, c = C[L.C_COSB], C[L.C_K:L.C_K + 4], C[L.C_CM:L.C_CM + 4]
    ku, cu, b = C[L.C_KU:L.C_KU + 3], C[L.C_CU:L.C_CU + 3], C[L.C_B:L.C_B + 4]
    kappa = C[L.C_KAPPA]
    w = 2 * math.pi * U[L.U_F_MESH]
    q_a1, q_b2, q_c1 = U[L.U_TAU_L1] / 0.1, U[L.U_TAU_IN] / 0.1, U[L.U_TAU_L2] / 0.1

    def f(delta, s):
        return np.where(delta > s, delta - s, np.where(delta < -s, delta + s, 0.0))

    def rhs(t, y):
        u, v = y[:6], y[6:]
        d = np.array([u[0] + u[2], u[1] + u[3], u[2] + u[4], u[3] + u[5]]) * cb
        dd = np.array([v[0] + v[2], v[1] + v[3], v[2] + v[4], v[3] + v[5]]) * cb
        tw = np.array([u[0] - u[1], u[2] - u[3], u[4] - u[5]])
        dtw = np.array([v[0] - v[1], v[2] - v[3], v[4] - v[5]])
        F = k * (1 + kappa * math.cos(w * t)) * f(d, b) + c * dd
        G = ku * tw + cu * dtw
        acc = np.array([q_a1 - F[0] * cb - G[0], -F[1] * cb + G[0],
                        -(F[0] + F[2]) * cb - G[1], q_b2 - (F[1] + F[3]) * cb + G[1],
                        q_c1 - F[2] * cb - G[2], -F[3] * cb + G[2]]) / m
        return np.concatenate([v, acc])
    return rhs


def deflections(y, cb):
    u = y[:6]
    return np.array([u[0] + u[2], u[1] + u[3], u[2] + u[4], u[3] + u[5]]) * cb


def accuracy_point(f_mesh, periods, rtol):
    L = core_module("layout")
    t_end = periods / f_mesh
    results = {}
    for tol in (rtol, 1e-12):
        seconds = math.inf
        for _ in range(REPEAT):                   # best of REPEAT: milliseconds are noisy
            model = new_model(mesh_phase_source=0, rtol=tol, atol=1e-12 * tol / rtol)
            model.set_input("f_mesh", f_mesh)
            model.initialize()
            y0 = model.S[L.S_Y:L.S_Y + 12].copy()
            seconds = min(seconds, timed(model.do_step, 0.0, t_end)[0])
        y = model.S[L.S_Y:L.S_Y + 12] - model.S[L.S_PITCHES] * model.C[L.C_PITCH] * \
            np.array([1, 1, -1, -1, 1, 1, 0, 0, 0, 0, 0, 0.0])
        results[tol] = (seconds, deflections(y, model.C[L.C_COSB]))
    rhs = python_rhs_factory(model)
    exact = results[1e-12][1]
    err_core = np.max(np.abs(results[rtol][1] - exact))
    # RK45 controls rtol*|u| on absolute coordinates that grow with the rotation, so at the
    # same rtol it is less accurate: tighten it until its error is no larger than the core's
    # (half-decade steps, so "no larger" stays close to "equal": RK45's cost grows by
    # 10**0.1 = 1.26 per half decade)
    for rk_rtol in rtol * 10.0 ** -np.arange(0.0, 3.01, 0.5):
        atol = np.concatenate([np.full(6, 1e-12), np.full(6, 1e-12 * model.C[L.C_W_N])])
        atol *= rk_rtol / rtol
        runs = [timed(lambda: solve_ivp(rhs, (0.0, t_end), y0, method="RK45", rtol=rk_rtol,
                                        atol=atol)) for _ in range(3)]
        seconds_rk45, sol = min(runs, key=lambda run: run[0])
        err_rk45 = np.max(np.abs(deflections(sol.y[:, -1], model.C[L.C_COSB]) - exact))
        if err_rk45 <= err_core:
            break
    return results[rtol][0], err_core, seconds_rk45, err_rk45, rk_rtol


# ---- fresh-process instantiation ----
INSTANTIATE = r"""
import sys, time
t0 = time.perf_counter()
sys.path.insert(0, {root!r})
from harness import fmi
with fmi.instance({path!r}) as inst:
    t1 = time.perf_counter()
    fmi.do_step(inst, 1e-3)
    t2 = time.perf_counter()
print(f"{{t1 - t0:.3f}} {{t2 - t1:.3f}}")
"""


def fresh_process(path, cache_dir=None):
    env = dict(os.environ)
    if cache_dir is not None:
        env["CROSSGEAR_CACHE_DIR"] = str(cache_dir)
    out = subprocess.run([sys.executable, "-c", INSTANTIATE.format(root=str(ROOT),
                                                                   path=str(path))],
                         env=env, capture_output=True, text=True, check=True)
    init, first_step = out.stdout.split()[-2:]
    return float(init), float(first_step)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="every 10th sweep point only")
    parser.add_argument("--no-cosim", action="store_true", help="leave section 5 out")
    args = parser.parse_args(argv)
    grid = GRID[::10] if args.quick else GRID
    with tempfile.TemporaryDirectory() as tmp:
        model = ROOT / "models" / "baseline.toml"
        paths = {backend: build_fmu(model, Path(tmp) / backend, backend=backend)
                 for backend in ("native", "pythonfmu")}
        sweep_core(grid[:3])                              # compile (or load) the core
        fresh_process(paths["pythonfmu"])                 # warm the cache for the FMU too
        periods = len(grid) * (SETTLE + RECORD) * 2
        # the FMUs and the core alternate, best of two each, so a busy moment hits all alike
        t_fmu = {backend: math.inf for backend in paths}
        t_core, t_engine = math.inf, math.inf
        for _ in range(2):
            for backend, path in paths.items():
                t_fmu[backend] = min(t_fmu[backend],
                                     sum(sweep_fmu(path, g) for g in (grid, grid[::-1])))
            t_core = min(t_core, sum(sweep_core(g) for g in (grid, grid[::-1])))
            t_engine = min(t_engine, sum(sweep_engine(paths["native"], g)
                                         for g in (grid, grid[::-1])))
        print(f"baseline sweep, {len(grid)} points x {SETTLE}+{RECORD} mesh periods, "
              "forward + backward, one worker (best of 2; the loop in a ready instance, "
              "instantiation in section 4)")
        for backend, path in paths.items():
            t_total = sum(timed(sweep_fmu, path, g)[0] for g in (grid, grid[::-1]))
            print(f"  {backend + ' FMU, fmpy:':22s}{t_fmu[backend]:7.2f} s   "
                  f"({t_fmu[backend] / periods * 1e6:.1f} us per mesh period; {t_total:.2f} s "
                  "with the two instantiations)")
        print(f"  {'numba core directly:':22s}{t_core:7.2f} s   ({t_core / periods * 1e6:.1f} us "
              "per mesh period)")
        print(f"  ratios: pythonfmu / native {t_fmu['pythonfmu'] / t_fmu['native']:.3f}, "
              f"native / bare core {t_fmu['native'] / t_core:.3f}, pythonfmu / bare core "
              f"{t_fmu['pythonfmu'] / t_core:.3f}")
        print(f"  harness sweep on the native FMU (engine, Poincaré steps, instantiation): "
              f"{t_engine:7.2f} s, {t_engine / t_fmu['native']:.3f} x its bare loop")

        print("\nscipy solve_ivp RK45, Python right-hand side, against the core at rtol 1e-8;"
              " RK45's rtol tightened until its error is no larger\n(errors: max |delta| "
              "deviation from the core at rtol 1e-12, m)")
        ratios = []
        for f_mesh, n in ((550.0, 50), (1000.0, 50), (2500.0, 50)):
            t_c, e_c, t_r, e_r, rk_rtol = accuracy_point(f_mesh, n, 1e-8)
            ratios.append(t_r / t_c)
            print(f"  {f_mesh:6.0f} Hz, {n} periods: core {t_c * 1e3:7.2f} ms (err {e_c:.1e})"
                  f"   RK45 rtol {rk_rtol:.0e} {t_r:6.2f} s (err {e_r:.1e})"
                  f"   speed-up {t_r / t_c:5.0f}x")
        print(f"  smallest speed-up: {min(ratios):.0f}x (target >= 100x)")

        print("\ninstantiate + initialize in a fresh process (then the first doStep)")
        for backend, path in paths.items():
            warm = fresh_process(path)
            with tempfile.TemporaryDirectory() as empty:
                cold = fresh_process(path, empty)
            print(f"  {backend}: warm compile cache {warm[0]:6.3f} s (+ {warm[1]:.3f} s), cold "
                  f"{cold[0]:6.3f} s (+ {cold[1]:.3f} s: the first doStep compiles the "
                  "pythonfmu core's integrator)")
        if not args.no_cosim:
            cosim_section("quick" if args.quick else "runup", Path(tmp))


def cosim_section(scenario: str, tmp: Path) -> None:
    combos = [(gear, "compiled", "calling") for gear in cosim_masters.GEARS]
    runs = {}
    for master in cosim_masters.MASTERS:
        for combo in combos:
            runs[master, combo] = cosim_masters.run(master, combo, scenario, None,
                                                    tmp / f"cosim-{master}-{combo[0]}")
    first = next(iter(runs.values()))
    print(f"\nthe drivetrain co-simulation, scenario {scenario} ({first['duration']:g} s "
          f"simulated, step {first['step']:g} s), each run in a fresh process: wall seconds "
          "per simulated second (gear/components/threads)")
    print("\n".join("  " + line for line in cosim_masters.speed_table(runs, combos)))
    print("\n".join("  " + line for line in cosim_masters.ratio_lines(runs, combos)))

if __name__ == "__main__":
    main()
