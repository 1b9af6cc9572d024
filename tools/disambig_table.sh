#!/usr/bin/env bash
# Reproduces the shape of the paper's Table II on synthetic episodes: every method on the same
# episodes with the same simulated user, one markdown row per method and ambiguity kind.
# Usage: tools/disambig_table.sh [EPISODES] [SEED]   (release build; about two minutes for 1000)
set -euo pipefail
cd "$(dirname "$0")/.."
n=${1:-1000}
seed=${2:-1}
cargo build --release --quiet -p igrasp --bin disambig
bin=target/release/disambig
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
echo "| ambiguity | initial accuracy | method | accuracy | questions | decision p50 (us) | p99 (us) | max (us) |"
echo "|---|---|---|---|---|---|---|---|"
for ambiguity in full category none mixed; do
    file="$dir/$ambiguity.jsonl"
    initial=$("$bin" gen --episodes "$n" --seed "$seed" --out "$file" --ambiguity "$ambiguity" | sed -E 's/.*initial accuracy ([0-9.]+).*/\1/')
    for method in randask reg fetch ingress attr; do
        "$bin" bench --episodes "$file" --method "$method" --seed "$seed" --json | tail -n 1 | python3 -c "
import json, sys
r = json.load(sys.stdin)
print(f\"| $ambiguity | $initial | {r['method']} | {r['accuracy']*100:.2f} % | {r['mean_questions']:.2f} | {r['decision_us_p50']:.1f} | {r['decision_us_p99']:.1f} | {r['decision_us_max']:.1f} |\")"
    done
done
