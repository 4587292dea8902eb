#!/usr/bin/env bash
# The policy at the paper's scale on a GPU, in one short run: `kt bench policy --config paper
# --timings` (inference and SGD-step times) while nvidia-smi samples the GPU's memory in use
# every 100 ms, so that the step time and the memory's high-water mark can be set against the
# paper's 0.7 s and 11 GB.
#
#   scripts/gpu_check.sh [KT] [OUT]
#
# KT: a `kt` built with the GPU backend, `cargo build --release --features policy/wgpu` (or
# `policy/cuda`); default target/release/kt. OUT: the folder for the files (default gpu_check):
# bench.txt (the bench's table), memory_used_mib.txt (the samples), gpu.csv (name, memory,
# driver), summary.md. CONFIG (default paper) and REPEATS (default 3) choose the bench's
# --config and --repeats. The machine needs no network: KT is the only file it runs.
set -euo pipefail
kt=${1:-target/release/kt}
out=${2:-gpu_check}
config=${CONFIG:-paper}
repeats=${REPEATS:-3}
[ -x "$kt" ] || { echo "gpu_check: $kt is not an executable kt" >&2; exit 2; }
mkdir -p "$out"
version=$("$kt" --version)

# GPU 0 only: the one burn's default device takes.
poller=
gpu="none found (no nvidia-smi, or it sees no GPU 0)"
if command -v nvidia-smi >/dev/null 2>&1 && nvidia-smi --id=0 -L >/dev/null 2>&1; then
  nvidia-smi --id=0 --query-gpu=name,memory.total,driver_version --format=csv > "$out/gpu.csv"
  gpu=$(tail -n +2 "$out/gpu.csv" | head -1)
  # The memory in use before the bench starts is subtracted: other processes' or the driver's.
  nvidia-smi --id=0 --query-gpu=memory.used --format=csv,noheader,nounits > "$out/memory_used_mib.txt"
  nvidia-smi --id=0 --query-gpu=memory.used --format=csv,noheader,nounits -lms 100 >> "$out/memory_used_mib.txt" &
  poller=$!
else
  echo "$gpu" > "$out/gpu.csv"
  : > "$out/memory_used_mib.txt"
fi
stop_poller() {
  if [ -n "$poller" ]; then
    kill "$poller" 2>/dev/null || true
    wait "$poller" 2>/dev/null || true
    poller=
  fi
}
trap stop_poller EXIT

start=$(date +%s)
status=0
"$kt" bench policy --config "$config" --timings --repeats "$repeats" > "$out/bench.txt" 2>&1 || status=$?
seconds=$(( $(date +%s) - start ))
stop_poller
cat "$out/bench.txt"

# The first sample is the memory in use before the bench; the highest is its high-water mark
# (sampled: a peak shorter than 100 ms may be missed).
memory=$(awk -F, 'NR == 1 { base = $1 + 0 } { if ($1 + 0 > peak) peak = $1 + 0 }
  END { if (NR < 2) print "not measured (no samples from nvidia-smi while the bench ran)";
        else printf "%d MiB at the highest, %d MiB above the %d MiB in use before the bench (%d samples)", peak, peak - base, base, NR }' \
  "$out/memory_used_mib.txt")
row() { grep -m1 "^$1" "$out/bench.txt" | sed 's/  */ /g' || echo "$1: not in the bench's output"; }
{
  echo "# GPU check: \`kt bench policy --config $config --timings --repeats $repeats\`"
  echo
  echo "- kt: $version"
  echo "- GPU: $gpu"
  echo "- bench exit status: $status, $seconds s in all"
  echo "- $(row 'SGD step, batch 4')"
  echo "- $(row 'inference (one observation)')"
  echo "- $(row 'inference (batch of 4)')"
  echo "- GPU memory: $memory"
  echo "- the paper's figures: 0.7 s per SGD step, 11 GB of GPU memory"
} > "$out/summary.md"
cat "$out/summary.md"
exit "$status"
