"""Memory kept and time taken per FMU instance in one process, native and pythonfmu builds side
by side (the pythonfmu slave keeps every instance alive to avoid pythonfmu 0.7's heap fault at
fmi2FreeInstance: see fmu_src/slave_template.py, _ALIVE; the native FMU frees everything).

Prints, per build, the resident-memory growth and the time per instantiate / initialize /
one 1 ms step / free cycle (fmpy FMU2Slave), measured over N cycles after a warm-up, and their ratio.

Run: python benchmarks/instance_memory.py [N]
"""
import resource
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import time                           # noqa: E402

from harness.build import build_fmu   # noqa: E402  (build tooling)
from fmpy import read_model_description   # noqa: E402
from fmpy.fmi2 import FMU2Slave           # noqa: E402

from harness import fmi               # noqa: E402


def rss_mib() -> float:
    with open("/proc/self/statm") as statm:
        pages = int(statm.read().split()[1])
    return pages * resource.getpagesize() / 2**20


def cycle(folder, md):
    """What a scripted fmpy run does per sample: instantiate, initialize, one 1 ms
    step, terminate, free; fmpy's FMU2Slave loads the binary for each instance."""
    slave = FMU2Slave(guid=md.guid, unzipDirectory=folder,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="cycle")
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    slave.doStep(0.0, 1e-3)
    slave.terminate()
    slave.freeInstance()


def measure(path, n):
    md = read_model_description(str(path))
    with fmi.extracted(path) as folder:
        for _ in range(3):
            cycle(folder, md)
        before, start = rss_mib(), time.perf_counter()
        for _ in range(n):
            cycle(folder, md)
        seconds, after = time.perf_counter() - start, rss_mib()
    return before, after, seconds / n


def main():
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 2000
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        for backend in ("native", "pythonfmu"):
            path = build_fmu(ROOT / "models" / "baseline.toml", Path(tmp) / backend,
                             backend=backend)
            results[backend] = measure(path, n)
    for backend, (before, after, each) in results.items():
        print(f"{backend}: {n} instantiate/initialize/1 ms step/free cycles: resident memory "
              f"{before:.1f} -> {after:.1f} MiB, {(after - before) / n * 2**20:.0f} B kept "
              f"per instance, {each * 1e3:.2f} ms per cycle")
    print(f"pythonfmu / native: {results['pythonfmu'][2] / results['native'][2]:.1f} x the time "
          "per cycle")

if __name__ == "__main__":
    main()
