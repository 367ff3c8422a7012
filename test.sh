#!/usr/bin/env bash
# Runs every test: Rust unit tests, the physics and integration tests in tests/, and the Python
# checks of the HDF5 output (tests/python). Installs what they need into .venv first.
set -euo pipefail
cd "$(dirname "$0")"
source scripts/env.sh
cargo build --release -p dem-cli
cargo test --release --workspace
python -m pytest -q tests/python
