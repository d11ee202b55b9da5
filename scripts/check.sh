#!/usr/bin/env bash
# Runs exactly what CI runs: set-up of what the tests need, formatting, lints, the
# dependency-direction check, docs and the whole test suite. Usage: scripts/check.sh
set -euo pipefail
cd "$(dirname "$0")/.."

export CARGO_INCREMENTAL="${CARGO_INCREMENTAL:-0}"
export CARGO_TERM_COLOR="${CARGO_TERM_COLOR:-never}"

scripts/setup.sh

# wgpu's Vulkan loader warns when XDG_RUNTIME_DIR is unset; give it a private directory.
if [ -z "${XDG_RUNTIME_DIR:-}" ] || [ ! -d "${XDG_RUNTIME_DIR}" ]; then
  XDG_RUNTIME_DIR="$(mktemp -d)"
  chmod 700 "$XDG_RUNTIME_DIR"
  export XDG_RUNTIME_DIR
fi

echo "== cargo fmt --check"
cargo fmt --all -- --check

echo "== cargo clippy"
cargo clippy --workspace --all-targets --locked -- -D warnings

echo "== the math crates and the engine (stage) depend on no GUI/GPU crate"
if cargo tree -p nlp -p skeleton -p optim -p muscle -p ergonomics -p stage -e normal --prefix none --locked \
    | grep -E '^(wgpu|egui|eframe|winit|egui-wgpu|egui_kittest)[ -]'; then
  echo "error: a math crate or the engine depends on a GUI or GPU crate" >&2
  exit 1
fi

echo "== the CLI without the app (--no-default-features) has no GUI/GPU crate, and builds"
if cargo tree -p mannequin --no-default-features -e normal --prefix none --locked \
    | grep -E '^(wgpu|egui|eframe|winit|egui-wgpu|egui_kittest|viewer)[ -]'; then
  echo "error: mannequin --no-default-features depends on a GUI or GPU crate" >&2
  exit 1
fi
cargo check -p mannequin --no-default-features --bins --locked --quiet

echo "== nothing reads outside the repository"
if grep -rnE '\.\./shared|/work/shared|\.\./\.\./\.\./' --include='*.rs' --include='*.py' --include='*.sh' \
    --include='*.toml' --exclude=check.sh crates src tests scripts bench; then
  echo "error: a file reads outside the repository (reference data belongs in data/)" >&2
  exit 1
fi

echo "== nlp depends on nothing but std"
if [ "$(cargo tree -p nlp -e normal --prefix none --locked | wc -l)" -ne 1 ]; then
  cargo tree -p nlp -e normal --locked >&2
  echo "error: nlp has a dependency" >&2
  exit 1
fi

echo "== muscle without its fem feature: no faer, pulp or rayon, and it builds and passes alone"
if cargo tree -p muscle --no-default-features -e normal --prefix none --locked \
    | grep -E '^(faer|pulp|rayon)'; then
  echo "error: muscle depends on the FEM stack without its fem feature" >&2
  exit 1
fi
cargo clippy -p muscle --no-default-features --all-targets --locked -- -D warnings
cargo test -p muscle --no-default-features --locked

echo "== cargo doc"
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --locked --quiet

echo "== cargo test"
cargo test --workspace --locked

echo "== the Python package: build it into .venv and run its tests (scripts/python.sh)"
scripts/python.sh test

echo "== fuzzing the readers (60 s a target; scripts/fuzz.sh)"
scripts/fuzz.sh 60
