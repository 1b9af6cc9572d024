#!/usr/bin/env bash
# State -> command latency at the arm over both controller backends, in one run, one after the
# other on the same machine: `igrasp hil --seconds S --backend shm|fci --json` (the arm on the
# real-time clock; over fci the fake robot behind the Franka Control Interface on loopback).
# Prints a markdown table of p50 / p99 / max and the commands lost.
#
#   tools/bench_backends.sh [SECONDS] [extra igrasp hil arguments...]
#   BIN_DIR=target/release tools/bench_backends.sh 60 --config shared.toml
set -euo pipefail
seconds=${1:-60}
shift || true
bin=${BIN_DIR:-target/release}
out=$(mktemp -d)
for backend in shm fci; do
  "$bin/igrasp" hil --seconds "$seconds" --grasps 1 --backend "$backend" --json "$@" \
    2> "$out/$backend.log" | tail -n 1 > "$out/$backend.json" || true
done
python3 - "$out" "$seconds" <<'PY'
import json, sys, pathlib
out, seconds = pathlib.Path(sys.argv[1]), sys.argv[2]
print(f"| backend ({seconds} s, real time) | state -> command p50 / p99 / max | lost commands | success rate | reflexes | outcome |")
print("|---|---|---|---|---|---|")
for backend in ("shm", "fci"):
    text = (out / f"{backend}.json").read_text().strip()
    if not text.startswith("{"):
        print(f"| {backend} | run failed: see {out / (backend + '.log')} | | | | |")
        continue
    r = json.loads(text)
    ok = "ok" if r["reflexes"] == 0 and not r["point_failures"] and r["grasp_ok"] is not False else "failed"
    print(f"| {backend} | {r['latency_us_p50']:.1f} / {r['latency_us_p99']:.1f} / {r['latency_us_max']:.0f} µs "
          f"| {r['lost_commands']} of {r['cycles']} | {r['success_rate']:.4f} | {r['reflexes']} | {ok} ({r['points']} points) |")
PY
