#!/usr/bin/env bash
# The stimulus suite drawn with seeds nothing was fitted on, scored as docs/evaluation.md
# ("Forward-camera configuration") scores it: per seed, collisions hit (an alarm from 10
# frames before the labelled region up to contact), how many of them >= 3 frames before
# contact, and negatives alarmed, for the whole suite and its three parts; then which clips
# fall short on how many seeds. About 1 min a seed here.
#
#   benchmarks/unseen_suites.sh [OUTDIR] [SEED ...]     (default /tmp/afvnn-unseen, seeds 2-9)
#
# Environment: CONFIG, the batch options for the model (default "--params forward-camera").
set -euo pipefail

out=${1:-/tmp/afvnn-unseen}
shift || true
seeds=("$@")
[ ${#seeds[@]} -gt 0 ] || seeds=(2 3 4 5 6 7 8 9)
config=${CONFIG:---params forward-camera}
mkdir -p "$out"

for seed in "${seeds[@]}"; do
  # A fresh suite each time: 'afvnn synth' merges into an existing labels.csv.
  rm -rf "$out/seed$seed"
  afvnn synth "$out/seed$seed" --suite all --seed "$seed" --quiet
  # shellcheck disable=SC2086  # CONFIG holds several words on purpose
  afvnn batch "$out/seed$seed" --labels "$out/seed$seed/labels.csv" $config --tolerance 10 \
    --quiet --json "$out/seed$seed.json" > /dev/null
done

python - "$out" "${seeds[@]}" <<'PY'
import json, sys
from collections import Counter

out, seeds = sys.argv[1], sys.argv[2:]
PARTS = {"approach": ("ttc_", "ego_"), "robot": ("robot_",)}


def part(name):
    return next((p for p, prefixes in PARTS.items() if name.startswith(prefixes)), "classic")


def line(rows):
    pos = [lat for kind, lat in rows if kind == "pos"]
    neg = [alarmed for kind, alarmed in rows if kind == "neg"]
    hits = sum(lat is not None for lat in pos)
    early = sum(lat is not None and lat >= 3 for lat in pos)
    return f"{hits}/{len(pos)} ({early}) at {sum(neg)}/{len(neg)}"


short = Counter()
print("seed: hits (>= 3 f) at negatives alarmed; all | approach | robot | classic")
for seed in seeds:
    doc = json.load(open(f"{out}/seed{seed}.json"))
    rows = {}
    for video in doc["videos"]:
        (model,) = video["models"].values()
        if video["truth"]:
            lat = model["metrics"]["regions"][0]["latency_frames"]
            rows[video["name"]] = ("pos", lat)
            if lat is None or lat < 3:
                short[video["name"]] += 1
        else:
            rows[video["name"]] = ("neg", bool(model["detected"]))
            if model["detected"]:
                short[video["name"]] += 1
    parts = [line(list(rows.values()))] + [
        line([r for n, r in rows.items() if part(n) == p]) for p in ("approach", "robot", "classic")]
    print(f"{seed}: " + " | ".join(parts))
print("short of the target (collision < 3 f early, or negative alarmed), seeds of", len(seeds))
for name, count in short.most_common():
    print(f"  {name}: {count}")
PY
