#!/usr/bin/env bash
# The project's test command (README, .ci/run): installs the external engines, then runs the whole
# suite (reduced specimens; a few minutes on 2 cores).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh || { [ "${CI:-}" = "true" ] && { echo "setup failed: YADE/LIGGGHTS are required in CI" >&2; exit 1; }; echo "setup: YADE/LIGGGHTS not installed; engine cross-checks will be skipped locally" >&2; }
cargo test --all-targets --no-fail-fast "$@"
