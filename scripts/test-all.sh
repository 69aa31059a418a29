#!/usr/bin/env bash
# All tests on a fresh machine: install what the build needs, then every test of the workspace.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
cargo test --workspace
