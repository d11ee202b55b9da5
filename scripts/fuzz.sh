#!/usr/bin/env bash
# Runs the coverage-guided fuzz targets of fuzz/ (cargo fuzz, libFuzzer with AddressSanitizer)
# for a bounded time each, from a copy of the corpus in fuzz/corpus (new inputs stay out of the
# repository). A crash fails the run and leaves its input in fuzz/artifacts/.
# Usage: scripts/fuzz.sh [SECONDS_PER_TARGET] [TARGET ...]   (default 60 s, every target)
set -euo pipefail
cd "$(dirname "$0")/.."

secs="${1:-60}"
shift || true
targets=("$@")
if [ "${#targets[@]}" -eq 0 ]; then
  targets=(scene obj gltf_import osim)
fi

if ! command -v cargo-fuzz >/dev/null 2>&1; then
  echo "== installing cargo-fuzz"
  cargo install cargo-fuzz --locked --version 0.13.2
fi
# libFuzzer's instrumentation needs nightly compiler flags; the stable toolchain accepts them
# with RUSTC_BOOTSTRAP.
export RUSTC_BOOTSTRAP=1

work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
for t in "${targets[@]}"; do
  mkdir -p "$work/$t"
  cp -r "fuzz/corpus/$t/." "$work/$t/"
  echo "== fuzzing $t for ${secs} s"
  (cd fuzz && cargo fuzz run "$t" "$work/$t" -- -max_total_time="$secs" -rss_limit_mb=4096 \
      -timeout=20 -print_final_stats=1 2>&1) | tee "$work/$t.log" | grep -E '^(#[0-9]+ +DONE|Done|stat::number_of_executed_units|==[0-9]+==ERROR|SUMMARY)' || true
  if ! grep -q 'Done ' "$work/$t.log"; then
    tail -40 "$work/$t.log"
    echo "error: fuzz target $t failed" >&2
    exit 1
  fi
done
