"""Running FMU calls in a fresh interpreter, for the component tests: a script made of a
prelude (imports and helpers, with {root} and {fmus} filled in) and a test's body, which ends
with done(...) printing "RESULT <json>". A fresh process per script, because a crash must fail
the test and not the test run, and because the process ends with os._exit (pythonfmu 0.7's
teardown)."""
from __future__ import annotations

import json
import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run_script(prelude: str, fmus: dict, body: str, timeout: float) -> dict:
    """Run prelude + body; the RESULT line as a dict, with the process's stderr."""
    script = (prelude.format(root=str(ROOT), fmus={k: str(v) for k, v in fmus.items()})
              + "try:\n" + textwrap.indent(textwrap.dedent(body), "    ")
              + "\nexcept BaseException:\n    traceback.print_exc()\n    sys.stderr.flush()\n"
              "    os._exit(1)\n")
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=timeout, cwd=ROOT)
    assert proc.returncode == 0, f"exit {proc.returncode}: {proc.stderr[-3000:]}"
    line = [x for x in proc.stdout.splitlines() if x.startswith("RESULT ")]
    assert line, proc.stdout[-2000:] + proc.stderr[-2000:]
    return {**json.loads(line[-1][7:]), "stderr": proc.stderr}


def model_description_xml(path: Path) -> ET.Element:
    """The modelDescription.xml of an FMU, parsed."""
    with zipfile.ZipFile(path) as z:
        return ET.fromstring(z.read("modelDescription.xml"))
