"""One long-lived interpreter that runs many FMU scripts, for property tests with many
examples (hypothesis): the imports, the FMU's extraction and the core's loading are paid once,
not once per example, and a crash or a hang is still seen by the example that caused it.

    worker = ExampleWorker(prelude)         # prelude: helpers; its done(**result) ends a body
    out = worker.run(body, timeout=120)     # the body's done(...) result, as a dict

Each body runs in a fresh namespace of the prelude's names, with the prelude's `logged` list
emptied first. A body that raises gives {"exception": traceback}. If the process dies (a
segmentation fault, os._exit) or a body runs past `timeout`, run() fails with AssertionError
naming the exit status or the timeout and the end of the process's stderr, and the next run()
starts a new process: the example that crashed is the one that fails.
"""
from __future__ import annotations

import json
import os
import select
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# The prelude's done() ends the body by raising _Done; the loop reads one JSON request a line
# ({"body": ...}) and answers with one "RESULT <json>" line.
_LOOP = '''
class _Done(BaseException):
    def __init__(self, result):
        self.result = result

def done(**result):
    result["errors"] = [m for s, m in logged if s >= 3]
    raise _Done(result)

import traceback as _traceback
_names = dict(globals())
for _line in sys.stdin:
    _request = json.loads(_line)
    logged.clear()
    _space = dict(_names)
    try:
        exec(_request["body"], _space)
        _out = {"exception": "the body ended without done(...)"}
    except _Done as _d:
        _out = _d.result
    except BaseException:
        _out = {"exception": _traceback.format_exc()}
    sys.stdout.write("RESULT " + json.dumps(_out) + "\\n")
    sys.stdout.flush()
sys.stdout.flush()
os._exit(0)
'''


class ExampleWorker:
    def __init__(self, prelude: str):
        self.prelude = prelude
        self.proc = None
        self.stderr = None

    def _start(self) -> None:
        self.stderr = tempfile.TemporaryFile()
        self.proc = subprocess.Popen([sys.executable, "-u", "-c", self.prelude + _LOOP],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=self.stderr, cwd=ROOT, text=True)

    def _stderr_tail(self) -> str:
        self.stderr.seek(0)
        return self.stderr.read().decode("utf-8", "replace")[-3000:]

    def _fail(self, why: str) -> None:
        tail = self._stderr_tail()
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait()
        self.proc = None
        raise AssertionError(f"{why}: {tail}")

    def run(self, body: str, timeout: float) -> dict:
        if self.proc is None or self.proc.poll() is not None:
            self._start()
        try:
            self.proc.stdin.write(json.dumps({"body": textwrap.dedent(body)}) + "\n")
            self.proc.stdin.flush()
        except BrokenPipeError:
            self._fail(f"the worker process had ended (exit {self.proc.poll()})")
        while True:
            ready, _, _ = select.select([self.proc.stdout], [], [], timeout)
            if not ready:
                self._fail(f"the example ran past {timeout:g} s (a hang)")
            line = self.proc.stdout.readline()
            if not line:
                self._fail(f"the worker process died (exit {self.proc.wait()}) in this example")
            if line.startswith("RESULT "):
                return json.loads(line[7:])

    def close(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.stdin.close()
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
        self.proc = None
