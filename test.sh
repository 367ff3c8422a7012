#!/usr/bin/env bash
# Runs every test: Rust unit tests, the physics and integration tests in tests/, and the Python
# tests (tests/python: the HDF5 output, the model atmosphere, the `dem` module). Installs what
# they need into .venv first, including the `dem` module itself (pip install ./crates/dem-py).
set -euo pipefail
cd "$(dirname "$0")"
source scripts/env.sh
cargo build --release -p dem-cli
# dem-py is a Python extension with no Rust tests; pip builds it below
cargo test --release --workspace --exclude dem-py
python -m pip install --quiet ./crates/dem-py
python -m pytest -q tests/python
