"""The tree's folders for the tests, wherever a test file sits in tests/'s sub-folders (which
mirror the packages): ROOT the repository, DATA tests/data (the recorded fingerprints and
orbits)."""
from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TESTS = ROOT / "tests"
DATA = TESTS / "data"
