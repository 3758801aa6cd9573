"""What the static transmission error costs the core (docs/model.md §2.9), side by side.

Prints, for a run in contact (550 Hz) and a separating one (1650 Hz), prescribed phase, the
seconds of one advance() over SECONDS simulated, for the numba core and the C core (the
native FMU's), each the best of REPEATS runs in ROUNDS fresh processes taken in turn (this
machine's timings wander by 20 % from one process to the next):
  1. this tree at ste = 0 against the commit before the error (REFERENCE, from `git archive`):
     the price of the error's branches when there is none (the numbers are the same bits);
  2. this tree with ste[1] = 1e-12 m (every operation of the error performed, the motion the
     same to far below the tolerance) against ste = 0: the price of the error itself;
  3. with ste[1] = 1 um against ste = 0 (the motion changes: more steps and events).

Run: python benchmarks/transmission_error_cost.py [--reference COMMIT]
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = "e5ad748"           # main before the transmission error
REPEATS, ROUNDS = 10, 3
CASES = {"550 Hz contact": 550.0, "1650 Hz separating": 1650.0}
SECONDS = 1.0                   # simulated per run

# the timed run, in a fresh process: the numba core of `tree` (its own compile cache), or
# its C core built into a temporary folder, advanced from the same start
SNIPPET = r'''
import ctypes, importlib, json, sys, tempfile, time
from pathlib import Path
tree, backend, f, values, repeats, seconds = sys.argv[1:7]
f, values, repeats, seconds = float(f), json.loads(values), int(repeats), float(seconds)
sys.path.insert(0, tree)
import numpy as np
from fmu_src.core_loader import load_core
pkg = load_core(Path(tree) / "fmu_src" / "crossgear_core")
GearTrain = importlib.import_module(pkg.__name__ + ".model").GearTrain
advance = importlib.import_module(pkg.__name__ + ".integrator").advance
L = importlib.import_module(pkg.__name__ + ".layout")
if backend == "C":
    from fmu_src.native.build import build_core
    lib = ctypes.CDLL(str(build_core(tempfile.mkdtemp(prefix="crossgear-bench-"))))
    array = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
    lib.advance.argtypes = [array, array, array, ctypes.c_double]
    advance = lib.advance
m = GearTrain({"mesh_phase_source": 0, "start_state": 0, **values}, {"f_mesh": f})
m.initialize()
def once():
    S = m.S.copy()
    t0 = time.perf_counter()
    assert advance(S, m.C, m.U, seconds) == 0
    return time.perf_counter() - t0, S[L.S_N_STEPS]
once()
runs = [once() for _ in range(repeats)]
print(json.dumps({"seconds": min(r[0] for r in runs), "steps": runs[0][1]}))
'''


def timed(tree: Path, backend: str, f: float, values: dict) -> dict:
    proc = subprocess.run([sys.executable, "-c", SNIPPET, str(tree), backend, str(f),
                           json.dumps(values), str(REPEATS), str(SECONDS)],
                          capture_output=True, text=True, check=True)
    return json.loads(proc.stdout.strip().splitlines()[-1])


def reference_tree(commit: str, folder: Path) -> Path:
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", commit], capture_output=True,
                             check=True)
    subprocess.run(["tar", "-x", "-C", str(folder)], input=archive.stdout, check=True)
    return folder


def best(runs: dict, key, result: dict) -> None:
    if key not in runs or result["seconds"] < runs[key]["seconds"]:
        runs[key] = result


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reference", default=REFERENCE)
    args = parser.parse_args()
    variants = {"before": {}, "ste = 0": {}, "ste[1] = 1e-12 m": {"ste[1]": 1e-12},
                "ste[1] = 1 um": {"ste[1]": 1e-6}}
    with tempfile.TemporaryDirectory(prefix="crossgear-ste-bench-") as tmp:
        before = reference_tree(args.reference, Path(tmp))
        print(f"seconds of one advance over {SECONDS:g} s simulated, best of {REPEATS} x "
              f"{ROUNDS} processes; ratios side by side")
        for name, f in CASES.items():
            for backend in ("numba", "C"):
                runs: dict = {}
                for _ in range(ROUNDS):              # in turn: drifts hit every variant alike
                    for v, values in variants.items():
                        best(runs, v, timed(before if v == "before" else ROOT, backend, f,
                                            values))
                zero = runs["ste = 0"]
                print(f"{name}, {backend} core:")
                print(f"  ste = 0 vs {args.reference}: {zero['seconds']:.4f} / "
                      f"{runs['before']['seconds']:.4f} s = "
                      f"{zero['seconds'] / runs['before']['seconds']:.3f}  (steps "
                      f"{zero['steps']:.0f} / {runs['before']['steps']:.0f})")
                for v in ("ste[1] = 1e-12 m", "ste[1] = 1 um"):
                    print(f"  {v} vs ste = 0: {runs[v]['seconds'] / zero['seconds']:.3f}  "
                          f"(steps {runs[v]['steps']:.0f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
