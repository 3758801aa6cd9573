"""The generated results documents of `crossgear atlas`, `cosim` and `crosscheck`, one module
each, on one frame (markdown.py), as harness/report_results.py is reproduce's.

Each command writes DIR/results.md from the results it holds in memory: the command line, the
date, the commit and machine, the digest of the sources that decide its numbers
(harness/sources.py, the command's set) and the numbers the topic documents cite. A copy of a
documented run is under docs/ (docs/regenerate.sh makes them all), and tests/test_documents.py
fails when a copy's digest is not this tree's or its options are not the documented ones.
"""
