#!/usr/bin/env bash
# Makes every generated document under docs/ again from fresh runs of this tree, with exactly
# the commands the topic documents name (tests/test_documents.py checks both: each copy's
# command line and its source digest):
#
#   crossgear atlas --vary load=50:400:8 --workers 2 -o out/atlas_load
#         -> docs/results-atlas-load.md, docs/figures/atlas_load.png      (docs/atlas.md)
#   crossgear atlas --vary "kappa[1]=0.05:0.35:7" --workers 2 -o out/atlas_kappa
#         -> docs/results-atlas-kappa.md, docs/figures/atlas_kappa.png    (docs/atlas.md)
#   crossgear sweep --workers 2 -o out/sweep.csv
#   crossgear cosim --sweep out/sweep.csv -o out/cosim
#         -> docs/results-cosim.md, docs/figures/cosim_envelope.png, cosim_time.png (docs/cosim.md)
#   crossgear crosscheck -o out/crosscheck
#         -> docs/results-crosscheck.md                                   (docs/fmi.md)
#   crossgear reproduce --workers 2 -o out/reproduce     (about 6 minutes on 2 cores)
#         -> docs/results.md, docs/figures/baseline_orbits.png            (README, docs/*.md)
#
# Each output folder above is removed first: atlas resumes from a store it finds, and a
# document must come from a run of this tree. Run from anywhere; it works in the tree's root.
#
#   bash docs/regenerate.sh                   # everything
#   bash docs/regenerate.sh --skip-reproduce  # all but reproduce (docs/results.md kept)
#
# Environment: PYTHON, the interpreter with the project's packages (default python). The
# commands run as `$PYTHON -m harness.cli` with this tree first on PYTHONPATH, which is
# `crossgear` of this tree even where an installed `crossgear` points at another checkout.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

SKIP_REPRODUCE=0
for arg in "$@"; do
    case "$arg" in
        --skip-reproduce) SKIP_REPRODUCE=1 ;;
        -h|--help) sed -n '2,26p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;;
        *) printf 'docs/regenerate.sh: unknown argument %s (see --help)\n' "$arg" >&2; exit 2 ;;
    esac
done

PYTHON=${PYTHON:-python}
export PYTHONPATH="$PWD${PYTHONPATH:+:$PYTHONPATH}"
STARTED=$SECONDS
TIMES=()

say() { printf 'docs/regenerate.sh: %s\n' "$*"; }

# crossgear ARGS...: the command of this tree, timed and announced
crossgear() {
    local began=$SECONDS
    say "[$(date +%H:%M:%S)] crossgear $*"
    "$PYTHON" -m harness.cli "$@"
    local took=$((SECONDS - began))
    TIMES+=("$(printf '%5d s  crossgear %s' "$took" "$*")")
    say "  done in ${took} s"
}

# copy FROM TO: a generated file into docs/
copy() {
    cp "$1" "$2"
    say "  $1 -> $2"
}

mkdir -p out docs/figures
rm -rf out/atlas_load out/atlas_kappa out/sweep.csv out/cosim out/crosscheck

crossgear atlas --vary load=50:400:8 --workers 2 -o out/atlas_load
copy out/atlas_load/results.md docs/results-atlas-load.md
copy out/atlas_load/atlas.png docs/figures/atlas_load.png

crossgear atlas --vary "kappa[1]=0.05:0.35:7" --workers 2 -o out/atlas_kappa
copy out/atlas_kappa/results.md docs/results-atlas-kappa.md
copy out/atlas_kappa/atlas.png docs/figures/atlas_kappa.png

crossgear sweep --workers 2 -o out/sweep.csv
crossgear cosim --sweep out/sweep.csv -o out/cosim
copy out/cosim/results.md docs/results-cosim.md
copy out/cosim/cosim_envelope.png docs/figures/cosim_envelope.png
copy out/cosim/cosim_time.png docs/figures/cosim_time.png

crossgear crosscheck -o out/crosscheck
copy out/crosscheck/results.md docs/results-crosscheck.md

if [ "$SKIP_REPRODUCE" = 1 ]; then
    say "reproduce skipped (--skip-reproduce): docs/results.md is kept as it is"
else
    rm -rf out/reproduce
    crossgear reproduce --workers 2 -o out/reproduce
    copy out/reproduce/results.md docs/results.md
    copy out/reproduce/orbits/baseline/orbits.png docs/figures/baseline_orbits.png
fi

say "the documents against this tree (tests/test_documents.py):"
"$PYTHON" -m pytest -q -p no:cacheprovider tests/test_documents.py || \
    say "tests/test_documents.py fails: see above (docs/results.md is checked too)"
say "steps:"
printf '  %s\n' "${TIMES[@]}"
say "all done in $((SECONDS - STARTED)) s; review and commit docs/results*.md and docs/figures/"
