#!/usr/bin/env bash
# Sets everything up, builds GpDmp.fmu and runs every test: cargo's (unit, integration,
# closed-loop MuJoCo) and the Python ones (fmpy, numpy cross-checks) in the project venv.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash packaging/setup.sh
cargo run --release --locked -p gpdmp-packaging --bin package-fmu
cargo test --workspace --locked
.venv/bin/python -m pytest -q tests
