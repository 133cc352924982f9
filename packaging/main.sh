#!/usr/bin/env bash
# Sets everything up, builds GpDmp.fmu and the host, and runs the main job on its
# defaults: the paper's experiments in MuJoCo, written to a new report folder.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash packaging/setup.sh
cargo run --release --locked -p gpdmp-packaging --bin package-fmu
cargo build --release --locked -p gpdmp-cli --bin gpdmp
target/release/gpdmp report "$@"
