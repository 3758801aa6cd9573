"""tests/example_worker.py: many examples in one interpreter, and each failure still the
example's own: a body's result, its exception, a crash (the process dies) and a hang (past
the timeout) each reported by the run() that caused it, and the next run() in a new process."""
import pytest

from tests.example_worker import ExampleWorker

PRELUDE = "import json, os, sys, time\nlogged = [(3, 'left over')]\nseen = []\n"


@pytest.fixture
def worker():
    w = ExampleWorker(PRELUDE)
    yield w
    w.close()


def test_results_exceptions_crashes_and_hangs_are_each_the_examples(worker):
    first = worker.run("seen.append(1); done(pid=os.getpid(), seen=len(seen))", 30)
    assert first["errors"] == [] and first["seen"] == 1      # logged emptied for every body
    again = worker.run("seen.append(2); done(pid=os.getpid(), seen=len(seen))", 30)
    assert again["pid"] == first["pid"]                       # the same interpreter
    assert "ZeroDivisionError" in worker.run("1 / 0", 30)["exception"]
    assert "without done" in worker.run("x = 1", 30)["exception"]
    with pytest.raises(AssertionError, match=r"died \(exit 3\)"):
        worker.run("sys.stderr.write('bye'); sys.stderr.flush(); os._exit(3)", 30)
    after = worker.run("done(pid=os.getpid())", 30)
    assert after["pid"] != first["pid"]                       # a new process after a crash
    with pytest.raises(AssertionError, match="ran past 0.5 s"):
        worker.run("time.sleep(30)", 0.5)
    assert worker.run("done(ok=True)", 30)["ok"] is True
