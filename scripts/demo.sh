#!/usr/bin/env bash
# The project's main job on the default embedded configuration (README "Run it").
# Until the edge runtime lands, that is the bridge demo: drive the mock car through a 1 m
# square in 0.1 m steps over the real protocol code and print its odometry after each leg.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
scripts/setup.sh
cargo run --release --locked -p firmware-bridge --bin car -- --link mock square "$@"
