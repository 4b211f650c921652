#!/usr/bin/env bash
# Do two rockdem binaries give the same results? Compares the engine's state hashes (bonded and
# unbonded bench, 1 and 2 threads), a quick reproduction of the paper's study (report.md and
# summary.csv, with the wall-clock column and line left out), and a reduced `rockdem run` of
# configs/gpm-paper.toml (curves, cracks, VTK files, report and summaries, without wall clocks and
# thread counts) by the old binary against the new one on every SIMD path this CPU runs
# (ROCKDEM_SIMD=avx512|avx2|portable).
#
#   scripts/same-results.sh OLD_BINARY NEW_BINARY
#
# e.g. after `git worktree add /tmp/old REV && cargo build --release --manifest-path /tmp/old/Cargo.toml`.
# Exit status 0 when everything matches, 1 otherwise. Work goes to a fresh temporary folder.
set -euo pipefail
old=${1:?usage: same-results.sh OLD_BINARY NEW_BINARY}
new=${2:?usage: same-results.sh OLD_BINARY NEW_BINARY}
work=$(mktemp -d)
status=0
hashes() {
  "$1" bench "--$2" --steps 300 --repeats 1 --threads 1 2 --json 2>/dev/null |
    python3 -c "import json,sys; print(' '.join(r['state_hash'] for r in json.load(sys.stdin)['runs']))"
}
for kind in bonded unbonded; do
  a=$(hashes "$old" $kind)
  b=$(hashes "$new" $kind)
  if [ "$a" = "$b" ]; then echo "bench --$kind: same state hashes ($a)"; else echo "bench --$kind: DIFFERENT ($a vs $b)"; status=1; fi
done
for which in old new; do
  bin=$old; [ $which = new ] && bin=$new
  "$bin" reproduce --quick --points 2 --scale 0.3 --rate 10 --out "$work/$which" >/dev/null 2>&1
done
strip() { sed -E 's/\| [0-9.]+ \|$/| wall |/; /wall clock/d' "$1"; }
if diff <(strip "$work/old/report.md") <(strip "$work/new/report.md") >"$work/report.diff" &&
  diff "$work/old/summary.csv" "$work/new/summary.csv" >>"$work/report.diff"; then
  echo "reproduce --quick: same report.md and summary.csv"
else
  echo "reproduce --quick: DIFFERENT (see $work/report.diff)"
  head -20 "$work/report.diff"
  status=1
fi
# rockdem run: the old binary's own choice of path against each path of the new one.
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
run() { # binary out [env]
  env ${3:+ROCKDEM_SIMD=$3} "$1" run "$repo/configs/gpm-paper.toml" --scale 0.3 --out "$2" --quiet >/dev/null 2>&1
}
clean() { # a run folder's result files, wall clocks and thread counts left out, as one text
  (cd "$1" && find . -type f \( -name '*.csv' -o -name '*.vtk' -o -name '*.json' -o -name '*.txt' \) | sort |
    while read -r f; do
      echo "== $f"
      sed -E 's/"(wall_clock_s|threads[a-z_]*|checkpoint_every_s)": *[0-9.e+-]+/"\1": -/g; /wall clock/d; s/ +[0-9]+( +[0-9.]+ MPa,)/ wall\1/' "$f"
    done)
}
run "$old" "$work/run-old"
for path in avx512 avx2 portable; do
  if ! ROCKDEM_SIMD=$path "$new" bench --steps 1 --warmup 0 --repeats 1 --threads 1 >/dev/null 2>&1; then
    echo "run ($path): not tested on this CPU"
    continue
  fi
  run "$new" "$work/run-$path" "$path"
  if diff <(clean "$work/run-old") <(clean "$work/run-$path") >"$work/run-$path.diff"; then
    echo "run ($path): same curves, cracks, VTK, report and summaries"
  else
    echo "run ($path): DIFFERENT (see $work/run-$path.diff)"
    head -20 "$work/run-$path.diff"
    status=1
  fi
done
exit $status
