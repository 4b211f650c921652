#!/usr/bin/env bash
# Side-by-side speed of rockdem, YADE and LIGGGHTS on the same 9,551-sphere cylinder packing.
#
#   scripts/bench/side_by_side.sh [ANCHORS_DIR] [--steps N] [--repeats K] [--threads "1 2"]
#                                 [--npre N] [--coordination Z|match] [--no-yade] [--no-liggghts] [--keep]
#
# ANCHORS_DIR holds the reference YADE/LIGGGHTS yardstick scripts and their copies of the packing
# (yade_triax.py, liggghts_triax.in, packing_xyzr.txt, packing.data, plate_*.stl, gpm-9551.csv);
# default: ../shared/anchors relative to the repository root. Those scripts are not part of rockdem:
# they are copied to a temporary folder and run there, never into the repository.
#
# Cases (µs per particle-step, median of --repeats runs, 1 process per thread count in turn):
#   bonded:   rockdem bench (parallel bonds d < 1.2(R1+R2))  vs  YADE JCFpm (same bonding rule)
#             yade -n -x -jT yade_triax.py --model jcfpm --steps N --warmup 500
#   unbonded: rockdem bench --unbonded (confined, pre-compressed to the coordination of LIGGGHTS'
#             plain run: same contacts; --coordination Z sets it, default "match", 4 without LIGGGHTS)
#             vs LIGGGHTS hooke/stiffness + history + sjkr + epsd2, rigid cylinder, pre-compressed
#             liggghts -echo none -in liggghts_triax.in -var nsteps N -var confine 1 -var npre 8000 -var vpre 0.1
#             (and its "plain" hooke/stiffness + history variant, -var plain 1); 2 threads = mpirun -np 2.
# The ratio column is other engine's µs ÷ rockdem's µs (> 1: rockdem is faster).
#
# Environment: CARGO_TARGET_DIR is honoured for the rockdem release build.
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
anchors="$repo/../shared/anchors"
steps=3000
repeats=3
threads="1 2"
npre=8000
coordination=match
run_yade=1
run_liggghts=1
keep=0
while [[ $# -gt 0 ]]; do
    case "$1" in
        --steps) steps=$2; shift 2 ;;
        --repeats) repeats=$2; shift 2 ;;
        --threads) threads=$2; shift 2 ;;
        --npre) npre=$2; shift 2 ;;
        --coordination) coordination=$2; shift 2 ;;
        --no-yade) run_yade=0; shift ;;
        --no-liggghts) run_liggghts=0; shift ;;
        --keep) keep=1; shift ;;
        -h|--help) sed -n '2,24p' "$0"; exit 0 ;;
        -*) echo "side_by_side.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
        *) anchors=$1; shift ;;
    esac
done

fail() { echo "side_by_side.sh: $*" >&2; exit 1; }

[[ -d "$anchors" ]] || fail "anchors folder '$anchors' not found; give the folder with yade_triax.py and liggghts_triax.in as the first argument"
for f in gpm-9551.csv; do
    [[ -f "$anchors/$f" ]] || fail "missing $anchors/$f"
done
if [[ $run_yade == 1 ]]; then
    for f in yade_triax.py packing_xyzr.txt; do [[ -f "$anchors/$f" ]] || fail "missing $anchors/$f (or pass --no-yade)"; done
    command -v yade >/dev/null || fail "yade not found on PATH (or pass --no-yade)"
fi
if [[ $run_liggghts == 1 ]]; then
    for f in liggghts_triax.in packing.data plate_bottom.stl plate_top.stl; do
        [[ -f "$anchors/$f" ]] || fail "missing $anchors/$f (or pass --no-liggghts)"
    done
    command -v liggghts >/dev/null || fail "liggghts not found on PATH (or pass --no-liggghts)"
fi
command -v python3 >/dev/null || fail "python3 is needed to read the JSON results"
[[ "$steps" =~ ^[0-9]+$ && "$steps" -gt 0 ]] || fail "--steps must be a positive integer"
[[ "$repeats" =~ ^[0-9]+$ && "$repeats" -gt 0 ]] || fail "--repeats must be a positive integer"
[[ "$coordination" == match || "$coordination" =~ ^[0-9]+([.][0-9]+)?$ ]] \
    || fail "--coordination must be a number (mean contacts per particle) or 'match', got '$coordination'"

work=$(mktemp -d "${TMPDIR:-/tmp}/rockdem-side-by-side.XXXXXX")
if [[ $keep == 0 ]]; then trap 'rm -rf "$work"' EXIT; else echo "work folder: $work" >&2; fi
cp "$anchors"/* "$work"/
chmod -R u+w "$work"
results="$work/results.tsv"   # case  engine  threads  us_per_particle_step  dt_s  note
: > "$results"

median() { python3 -c 'import sys,statistics; v=sorted(float(x) for x in sys.argv[1:]); print(v[(len(v)-1)//2])' "$@"; }

# ---- rockdem ----
echo "== building rockdem (release)" >&2
(cd "$repo" && cargo build --release --quiet)
rockdem="${CARGO_TARGET_DIR:-$repo/target}/release/rockdem"
[[ -x "$rockdem" ]] || fail "rockdem binary not found at $rockdem"
rockdem_bench() { # mode [extra bench arguments...]
    local mode=$1; shift
    echo "== rockdem bench --$mode --steps $steps --repeats $repeats --threads $threads $*" >&2
    # shellcheck disable=SC2086
    "$rockdem" bench --"$mode" --json --specimen "$work/gpm-9551.csv" --steps "$steps" \
        --repeats "$repeats" --threads $threads "$@" > "$work/rockdem-$mode.json"
    python3 - "$work/rockdem-$mode.json" "$mode" >> "$results" <<'EOF'
import json, sys
r = json.load(open(sys.argv[1]))
for run in r["runs"]:
    note = "SIMD path %s, coord %.2f, bonds/particle %.2f%s" % (
        r["contact_kernel"], run["coordination"], run["bonds_per_particle"],
        "" if r["deterministic"] else ", NOT DETERMINISTIC")
    print("%s\trockdem\t%d\t%.4f\t%.4e\t%s" % (sys.argv[2], run["threads"], run["us_per_particle_step"], run["dt_s"], note))
EOF
}
rockdem_bench bonded

# ---- YADE JCFpm ----
if [[ $run_yade == 1 ]]; then
    for t in $threads; do
        vals=()
        for ((k = 1; k <= repeats; k++)); do
            echo "== yade -j$t jcfpm --steps $steps (repeat $k/$repeats)" >&2
            (cd "$work" && yade -n -x -j"$t" yade_triax.py --model jcfpm --steps "$steps" --warmup 500 \
                > "yade-$t-$k.log" 2>&1) || fail "yade failed; see $work/yade-$t-$k.log (use --keep)"
            v=$(python3 -c '
import json, sys
line = [l for l in open(sys.argv[1]) if l.startswith("RESULT ")][-1]
r = json.loads(line[len("RESULT "):])
print("%.6f %.4e %.2f" % (r["us_per_particle_step"], r["dt"], r["bonds_per_particle"]))' "$work/yade-$t-$k.log") \
                || fail "no RESULT line in $work/yade-$t-$k.log"
            read -r us dt bpp <<< "$v"
            vals+=("$us")
        done
        printf 'bonded\tyade-jcfpm\t%s\t%s\t%s\t%s\n' "$t" "$(median "${vals[@]}")" "$dt" \
            "bonded partners/particle $bpp (= 2 x bonds/particle)" >> "$results"
    done
fi

# ---- LIGGGHTS ----
liggghts_run() { # threads variant(full|plain) log
    local t=$1 plain=0 log=$3
    [[ $2 == plain ]] && plain=1
    local cmd=(liggghts -echo none -in liggghts_triax.in -log "$log" -var nsteps "$steps" -var confine 1
               -var npre "$npre" -var vpre 0.1 -var plain "$plain")
    if [[ $t -gt 1 ]]; then cmd=(mpirun --allow-run-as-root --oversubscribe -np "$t" "${cmd[@]}"); fi
    (cd "$work" && "${cmd[@]}" > "$log.screen" 2>&1) || fail "liggghts failed; see $work/$log.screen (use --keep)"
}
if [[ $run_liggghts == 1 ]]; then
    for variant in full plain; do
        for t in $threads; do
            vals=()
            for ((k = 1; k <= repeats; k++)); do
                echo "== liggghts $variant np=$t --steps $steps (repeat $k/$repeats)" >&2
                log="lig-$variant-$t-$k.log"
                liggghts_run "$t" "$variant" "$log"
                v=$(python3 - "$work/$log" <<'EOF'
import re, sys
text = open(sys.argv[1]).read()
loops = re.findall(r"Loop time of ([0-9.eE+-]+) on \d+ procs for (\d+) steps with (\d+) atoms", text)
if not loops:
    sys.exit("no Loop time line")
t, n, atoms = loops[-1]
# last thermo line of the timed run: step atoms ke c_ncont v_cpp
rows = [l.split() for l in text.splitlines() if re.match(r"^\s*\d+\s+\d+\s+\S+\s+\S+\s+\S+\s*$", l)]
cpp = float(rows[-1][4]) if rows else float("nan")
print("%.6f %.2f" % (float(t) / (int(n) * int(atoms)) * 1e6, cpp))
EOF
                ) || fail "cannot read the timing in $work/$log"
                read -r us cpp <<< "$v"
                vals+=("$us")
            done
            dt=$(sed -n 's/^variable *dt *equal *\([0-9.eE+-]*\).*/\1/p' "$work/liggghts_triax.in")
            printf 'unbonded\t%s\t%s\t%s\t%s\t%s\n' "liggghts-$variant" "$t" "$(median "${vals[@]}")" "${dt:-nan}" \
                "coord $cpp (contact/atom)" >> "$results"
        done
    done
fi

# ---- rockdem unbonded, at the coordination of LIGGGHTS' plain run (same contacts) ----
if [[ $coordination == match ]]; then
    first_t=${threads%% *}
    coordination=$(awk -F'\t' -v t="$first_t" '$2 == "liggghts-plain" && $3 == t { sub(/^coord /, "", $6); sub(/ .*/, "", $6); print $6 }' "$results")
    if [[ -z "$coordination" || "$coordination" == nan ]]; then
        coordination=4
        echo "== no LIGGGHTS coordination to match; rockdem pre-compresses to coordination $coordination" >&2
    else
        echo "== matching LIGGGHTS plain ($first_t process(es)): rockdem pre-compresses to coordination $coordination" >&2
    fi
fi
rockdem_bench unbonded --target-coordination "$coordination"

# ---- table ----
python3 - "$results" "$steps" "$repeats" <<'EOF'
import sys
rows = [l.rstrip("\n").split("\t") for l in open(sys.argv[1]) if l.strip()]
ours = {(r[0], r[2]): (float(r[3]), float(r[4])) for r in rows if r[1] == "rockdem"}
cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), "unknown")
print("CPU: %s" % cpu)
print("side by side: %s timed steps, median of %s runs, us per particle-step (lower is faster)" % (sys.argv[2], sys.argv[3]))
print("ratio = engine us / rockdem us for the same case and thread count (> 1: rockdem faster);")
print("per sim. time = the same ratio for equal simulated time (us/particle-step / dt): the engines use different time steps")
print()
print("| case | engine | threads | us/particle-step | dt [s] | ratio vs rockdem | ratio per sim. time | notes |")
print("|---|---|---|---|---|---|---|---|")
for case, engine, t, us, dt, note in rows:
    us, dt = float(us), float(dt)
    ref = ours.get((case, t))
    if engine == "rockdem" or ref is None:
        ratio = per_time = "-"
    else:
        ratio = "%.2f" % (us / ref[0])
        per_time = "%.2f" % ((us / dt) / (ref[0] / ref[1]))
    print("| %s | %s | %s | %.3f | %.3e | %s | %s | %s |" % (case, engine, t, us, dt, ratio, per_time, note))
EOF
