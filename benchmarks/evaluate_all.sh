#!/usr/bin/env bash
# Regenerate the results tables of docs/evaluation.md with the model's current defaults.
#
#   benchmarks/evaluate_all.sh [OUTDIR]        (default /tmp/afvnn-eval)
#
# Environment: AFVNN_REAL_CLIPS (default ../shared/data/real-clips, beside the
# repository), JOBS (default 2), TOLERANCE (default 0). Writes OUTDIR/{real-clips,suite}.{json,md,xml} (AFVNN alone) and
# OUTDIR/{real-clips,suite}-both.{json,md,xml} (AFVNN and LGMD side by side, one decode);
# the clips are read in place, never copied. A batch exit status of 1 (a missed video, a regression)
# is reported, not fatal: the tables are still wanted.
set -euo pipefail

out=${1:-/tmp/afvnn-eval}
clips=${AFVNN_REAL_CLIPS:-$(dirname "$0")/../../shared/data/real-clips}
jobs=${JOBS:-2}
tolerance=${TOLERANCE:-0}
mkdir -p "$out"

evaluate() {  # evaluate NAME FOLDER LABELS [BATCH OPTIONS...]
    local name=$1 folder=$2 labels=$3 start=$SECONDS status=0
    shift 3
    afvnn batch "$folder" --labels "$labels" --jobs "$jobs" --tolerance "$tolerance" --quiet \
        --json "$out/$name.json" --markdown "$out/$name.md" --junit "$out/$name.xml" "$@" \
        || status=$?
    echo "$name: exit $status, $((SECONDS - start)) s -> $out/$name.md"
    [ "$status" -le 1 ]
}

evaluate_both() {  # evaluate_both NAME FOLDER LABELS: AFVNN alone, then AFVNN beside LGMD
    evaluate "$1" "$2" "$3"
    evaluate "$1-both" "$2" "$3" --model afvnn,lgmd
}

if [ -f "$clips/labels.csv" ]; then
    evaluate_both real-clips "$clips" "$clips/labels.csv"
else
    echo "real clips not found at $clips: skipped"
fi

# A fresh suite each time: 'afvnn synth' merges into an existing labels.csv.
rm -rf "$out/suite-videos"
afvnn synth "$out/suite-videos" --suite classic --quiet
evaluate_both suite "$out/suite-videos" "$out/suite-videos/labels.csv"
