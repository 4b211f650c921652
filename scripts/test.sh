#!/usr/bin/env bash
# The project's test command (README, .ci/run): installs the external engines, starts a
# single-node Slurm cluster (scripts/slurm/start.sh, as root), then runs the whole
# suite (reduced specimens; about half an hour on 2 cores, docs/benchmarks.md).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh || { [ "${CI:-}" = "true" ] && { echo "setup failed: YADE/LIGGGHTS are required in CI" >&2; exit 1; }; echo "setup: YADE/LIGGGHTS not installed; engine cross-checks will be skipped locally" >&2; }
if [ "$(id -u)" -eq 0 ]; then
  scripts/slurm/start.sh || { [ "${CI:-}" = "true" ] && { echo "setup failed: a Slurm cluster is required in CI" >&2; exit 1; }; echo "setup: no Slurm cluster; the Slurm executor tests will be skipped locally" >&2; }
else
  echo "setup: not root, so scripts/slurm/start.sh cannot start a Slurm cluster here; the Slurm tests need one" >&2
fi
cargo test --all-targets --no-fail-fast "$@"
