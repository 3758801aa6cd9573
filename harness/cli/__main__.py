"""`python -m harness.cli ...` is `crossgear ...`."""
from harness.cli import entry

entry()
