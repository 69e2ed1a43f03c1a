#!/usr/bin/env bash
# Regenerate the results tables of docs/evaluation.md with the model's current defaults.
#
#   benchmarks/evaluate_all.sh [OUTDIR]        (default /tmp/afvnn-eval)
#
# Environment: AFVNN_REAL_CLIPS (default /work/shared/data/real-clips), JOBS (default 2),
# TOLERANCE (default 0). Writes OUTDIR/{real-clips,suite}.{json,md,xml}; the clips are
# read in place, never copied. A batch exit status of 1 (a missed video, a regression)
# is reported, not fatal: the tables are still wanted.
set -euo pipefail

out=${1:-/tmp/afvnn-eval}
clips=${AFVNN_REAL_CLIPS:-/work/shared/data/real-clips}
jobs=${JOBS:-2}
tolerance=${TOLERANCE:-0}
mkdir -p "$out"

evaluate() {  # evaluate NAME FOLDER LABELS
    local start=$SECONDS status=0
    afvnn batch "$2" --labels "$3" --jobs "$jobs" --tolerance "$tolerance" --quiet \
        --json "$out/$1.json" --markdown "$out/$1.md" --junit "$out/$1.xml" || status=$?
    echo "$1: exit $status, $((SECONDS - start)) s -> $out/$1.md"
    [ "$status" -le 1 ]
}

if [ -f "$clips/labels.csv" ]; then
    evaluate real-clips "$clips" "$clips/labels.csv"
else
    echo "real clips not found at $clips: skipped"
fi

# A fresh suite each time: 'afvnn synth' merges into an existing labels.csv.
rm -rf "$out/suite-videos"
afvnn synth "$out/suite-videos" --quiet
evaluate suite "$out/suite-videos" "$out/suite-videos/labels.csv"
