#!/usr/bin/env bash
# The project's test command (README "Run the tests", and what .ci/run calls): installs the
# native libraries if needed, then runs every test of the workspace.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
scripts/setup.sh
cargo test --workspace --locked "$@"
