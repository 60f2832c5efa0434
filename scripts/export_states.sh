#!/usr/bin/env bash
# Export copies of an R1 run's state (e.g. runs/r1_stairs/snapshots/state-*.pt) as ONNX candidates for
# rl.select: scripts/export_states.sh CONFIG OUT_DIR STATE.pt [STATE.pt ...]
# Each state is exported with `python -m fly_g1_policy.rl --export-only --which last` from a scratch run
# directory; the candidate is OUT_DIR/<state name>.onnx (+ provenance and log).
set -euo pipefail
[ $# -ge 3 ] || { echo "usage: $0 CONFIG OUT_DIR STATE.pt [STATE.pt ...]" >&2; exit 2; }
config=$1; out=$2; shift 2
mkdir -p "$out"
for state in "$@"; do
  [ -f "$state" ] || { echo "$0: no such state file: $state" >&2; exit 2; }
  scratch=$(mktemp -d)
  trap 'rm -rf "$scratch"' EXIT
  cp "$state" "$scratch/state.pt"
  name=$(basename "$state" .pt)
  python -m fly_g1_policy.rl --config "$config" --out "$scratch" --export-only --which last \
    --export "$out/$name.onnx" --no-progress
  rm -rf "$scratch"
  trap - EXIT
done
