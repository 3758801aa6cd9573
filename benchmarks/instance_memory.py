"""Memory kept per FMU instance in one process (the slave keeps every instance alive to avoid
pythonfmu 0.7's heap fault at fmi2FreeInstance: see fmu_src/slave_template.py, _ALIVE).

Prints the resident-memory growth per instantiate / step / free cycle, measured over N cycles
after a warm-up, side by side with the process's size.

Run: python benchmarks/instance_memory.py [N]
"""
import resource
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from fmu_src.exporter import export   # noqa: E402  (build tooling)
from harness import fmi               # noqa: E402


def rss_mib() -> float:
    with open("/proc/self/statm") as statm:
        pages = int(statm.read().split()[1])
    return pages * resource.getpagesize() / 2**20


def cycle(folder):
    with fmi.instance(folder) as inst:
        fmi.do_steps(inst, 10, 1e-3)


def main():
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 50
    with tempfile.TemporaryDirectory() as tmp:
        path = export(ROOT / "models" / "baseline.toml", tmp)
        with fmi.extracted(path) as folder:
            for _ in range(3):
                cycle(folder)
            before = rss_mib()
            for _ in range(n):
                cycle(folder)
            after = rss_mib()
    print(f"{n} instantiate/step/free cycles: resident memory {before:.1f} -> {after:.1f} MiB, "
          f"{(after - before) / n * 1024:.0f} KiB kept per instance")


if __name__ == "__main__":
    main()
