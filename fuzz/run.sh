#!/usr/bin/env bash
# Runs every fuzz target with cargo fuzz on nightly Rust, one after another,
# for SECONDS each (default 600), and prints what each did: executions, the
# coverage libFuzzer reached, and any crash. Not part of CI: CI replays the
# seed corpus and every crash file on stable (core/tests/fuzz_corpus.rs).
#
#   fuzz/run.sh [SECONDS] [TARGET…]
#
# New inputs go to a work corpus outside the repository ($FUZZ_WORK, default
# /tmp/gyrolens-fuzz); the committed seeds in fuzz/corpus/ are only read.
# A crash leaves its input in fuzz/artifacts/TARGET/: fix the code, keep the
# file (the replay test then guards it), and commit both.
set -uo pipefail
cd "$(dirname "$0")"
seconds="${1:-600}"
shift || true
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
  targets=(container sample camera profile jsonl picture calibration_view)
fi
work="${FUZZ_WORK:-/tmp/gyrolens-fuzz}"
for target in "${targets[@]}"; do
  mkdir -p "$work/$target" "artifacts/$target"
  log="$work/$target.log"
  cargo +nightly fuzz run "$target" "$work/$target" "corpus/$target" -- \
    -max_total_time="$seconds" -rss_limit_mb=4096 -timeout=30 \
    -print_final_stats=1 >"$log" 2>&1
  status=$?
  runs=$(grep -oE 'stat::number_of_executed_units: [0-9]+' "$log" | grep -oE '[0-9]+$' | tail -1)
  last=$(grep -E '^#[0-9]+' "$log" | tail -1)
  cov=$(echo "$last" | grep -oE 'cov: [0-9]+' | grep -oE '[0-9]+')
  features=$(echo "$last" | grep -oE 'ft: [0-9]+' | grep -oE '[0-9]+')
  corpus=$(echo "$last" | grep -oE 'corp: [0-9]+' | grep -oE '[0-9]+')
  if [ $status -eq 0 ]; then
    echo "$target: ${runs:-?} executions in ${seconds} s, coverage ${cov:-?} edges, ${features:-?} features, ${corpus:-?} inputs kept"
  else
    echo "$target: stopped after ${runs:-?} executions (exit $status): see $log and artifacts/$target/"
  fi
done
