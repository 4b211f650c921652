#!/usr/bin/env bash
# YADE as the laboratory: hidden effects that rockdem did not make, diagnosed from a user's guess.
#
#   scripts/yade_laboratory.sh OUT [--scale S] [--packings P] [--evaluations N] [--sequence N]
#                              [--finalists N] [--cases "partial_bonding strength_scatter ..."]
#                              [--no-cracks] [--no-known] [--cycles "E1 E2 ..."] [--plan]
#
# For every case, YADE JCFpm runs rockdem's deck of the truth (configs/gpm-text-implied.toml with
# moment-free bonds, OUT/base.toml, plus the hidden effect in YADE's own terms) at sigma3 = 3
# and 9 MPa (`rockdem synthesize --engine yade --cracks`: the curves carry YADE's tensile and
# shear bond breaks, and the misfit compares the tensile fraction of the cracks at the peak;
# --no-cracks leaves them out), and `rockdem diagnose` starts from the model a user would write:
# E* and E-bar* 25 % high, c-bar and sigma-bar_c 10 % high, no effect. Where the user knows a
# setting of the specimens (the layer thickness they were printed with), the candidate of that
# kind is given it
# (OUT/<case>/known.toml, `diagnose --candidate-settings`; --no-known leaves it out). Cases:
#   partial_bonding, strength_scatter, layer_anisotropy, bond_stiffness_scatter  (hidden effects)
#   clean     no effect, and the model is the truth's base (nothing to find, nothing to re-fit)
#   mis_set   no effect, the user's guess (only a re-calibration is needed)
# OUT/<case>/ holds truth.toml, model.toml, lab.csv (YADE's curves) and the diagnosis; OUT/matrix.md
# the table: the outcome, the rank of the hidden effect among the finalists (lowest mean misfit
# first) and in the screening, the misfits, and the noise level: rockdem's model of the truth
# against YADE's curves over the same packings (`rockdem compare --packings`). OUT must not
# exist (nothing is overwritten); a case whose diagnosis.json exists is skipped, so a stopped run
# is resumed by running it again with --resume. --cycles runs every test, in YADE and in every
# model, with unload-reload cycles at these axial strains, unloading to 30 % of q (the lab's
# protocol, so the user's model has it too); the misfit then compares the unloading moduli. Each case's lab noise has its own seed, the same
# whichever cases run with it (partial_bonding 11 ... mis_set 16, the order above); --plan prints
# the cases and their seeds and runs nothing.
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
scale=0.5
packings=3
evaluations=12
sequence=6
finalists=3
resume=0
cracks=--cracks
known=1
cycles=""
plan=0
all_cases="partial_bonding strength_scatter layer_anisotropy bond_stiffness_scatter clean mis_set"
cases=$all_cases
out=""
while [[ $# -gt 0 ]]; do
    case "$1" in
        --scale) scale=$2; shift 2 ;;
        --packings) packings=$2; shift 2 ;;
        --evaluations) evaluations=$2; shift 2 ;;
        --sequence) sequence=$2; shift 2 ;;
        --finalists) finalists=$2; shift 2 ;;
        --cases) cases=$2; shift 2 ;;
        --resume) resume=1; shift ;;
        --no-cracks) cracks=""; shift ;;
        --no-known) known=0; shift ;;
        --cycles) cycles=$2; shift 2 ;;
        --plan) plan=1; shift ;;
        -h|--help) awk 'NR > 1 && !/^#/ {exit} NR > 1' "$0"; exit 0 ;;
        -*) echo "yade_laboratory.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
        *) out=$1; shift ;;
    esac
done
fail() { echo "yade_laboratory.sh: $*" >&2; exit 1; }
[[ -n "$out" ]] || fail "give the output folder (see --help)"
if [[ -e "$out" && $resume == 0 ]]; then
    fail "'$out' exists; give a new folder, or --resume to continue a run of this script there"
fi
if [[ $resume == 1 && -e "$out" && ! -f "$out/.yade-laboratory" ]]; then
    fail "'$out' was not made by this script; nothing is written there"
fi
# The seed of a case's lab noise: 11 + its place in the list of all cases.
noise_seed() {
    local k=11 c
    for c in $all_cases; do
        [[ $c == "$1" ]] && { echo $k; return; }
        k=$((k + 1))
    done
    fail "unknown case '$1' (allowed: $all_cases)"
}
for c in $cases; do
    noise_seed "$c" >/dev/null
done
if [[ $plan == 1 ]]; then
    for c in $cases; do echo "$c noise seed $(noise_seed "$c")"; done
    exit 0
fi
if [[ -e "$out" && ! -f "$out/base.toml" ]] && compgen -G "$out/*/truth.toml" > /dev/null; then
    fail "'$out' holds cases made without OUT/base.toml (their truth's bonds carried moments, which YADE drops); give a new folder"
fi
command -v yade >/dev/null || fail "yade not found on PATH (scripts/setup.sh installs it)"
mkdir -p "$out"
touch "$out/.yade-laboratory"

( cd "$repo" && cargo build --release --quiet )
rockdem="${CARGO_TARGET_DIR:-$repo/target}/release/rockdem"
# The base model: configs/gpm-text-implied.toml with bonds that carry no moment (beta-bar = 0,
# no bending or twisting stiffness), the model both engines run: JCFpm transmits no bond moment,
# and `synthesize --engine yade` refuses a truth whose bonds carry one.
base="$out/base.toml"
if [[ ! -f "$base" ]]; then
    sed -e 's/^moment_contribution_factor = .*/moment_contribution_factor = 0.0  # beta-bar: JCFpm bonds carry no moment\nbond_moment_stiffness = false/' \
        "$repo/configs/gpm-text-implied.toml" > "$base.part"
    grep -q '^bond_moment_stiffness = false' "$base.part" || fail "configs/gpm-text-implied.toml: no moment_contribution_factor line to replace"
    mv "$base.part" "$base"
fi

# The hidden effect of a case, as a TOML block.
effect_block() {
    case "$1" in
        partial_bonding) printf '\n[[effects]]\nkind = "partial_bonding"\nunbonded_fraction = 0.3\nseed = 5\n' ;;
        strength_scatter) printf '\n[[effects]]\nkind = "strength_scatter"\ncov = 0.5\nseed = 3\n' ;;
        layer_anisotropy) printf '\n[[effects]]\nkind = "layer_anisotropy"\nlayer_thickness_mm = 1.5\nstrength_factor = 0.4\n' ;;
        bond_stiffness_scatter) printf '\n[[effects]]\nkind = "bond_stiffness_scatter"\ncov = 0.6\nseed = 4\n' ;;
        *) ;;
    esac
}

# What the user knows of the specimens before any test, as candidate settings (`diagnose
# --candidate-settings`): the layers they were printed in. Strengths and scatters are unknown.
known_block() {
    case "$1" in
        layer_anisotropy) printf '[[effects]]\nkind = "layer_anisotropy"\nlayer_thickness_mm = 1.5\nlayer_normal = [0.0, 0.0, 1.0]\n' ;;
        *) ;;
    esac
}

# The lab's unload-reload cycles (--cycles), as a TOML table for the truth and the model alike.
cycles_block() {
    [[ -n "$cycles" ]] || return 0
    printf '\n[test.unload_reload]\nat_axial_strain = [%s]\nto_fraction = 0.3\n' "$(echo $cycles | sed 's/ /, /g')"
}

# The user's guess: E*, E-bar* x 1.25; c-bar, sigma-bar_c x 1.1 (the base's values are 1 GPa and
# 10 MPa).
guess() {
    sed -e 's/^contact_modulus_gpa = 1\.0 /contact_modulus_gpa = 1.25 /' \
        -e 's/^bond_modulus_gpa = 1\.0 /bond_modulus_gpa = 1.25 /' \
        -e 's/^bond_tensile_strength_mpa = 10\.0 /bond_tensile_strength_mpa = 11.0 /' \
        -e 's/^bond_cohesion_mpa = 10\.0 /bond_cohesion_mpa = 11.0 /' \
        -e 's/^name = .*/name = "user-guess"/' "$base"
}

for c in $cases; do
    seed=$(noise_seed "$c")
    dir="$out/$c"
    if [[ -f "$dir/diagnosis/diagnosis.json" ]]; then
        echo "== $c: done, skipped"
        continue
    fi
    mkdir -p "$dir"
    { sed -e "s/^name = .*/name = \"truth-$c\"/" "$base"; effect_block "$c"; cycles_block; } > "$dir/truth.toml"
    if [[ $c == clean ]]; then
        { sed -e 's/^name = .*/name = "user-guess"/' "$base"; cycles_block; } > "$dir/model.toml"
    else
        { guess; cycles_block; } > "$dir/model.toml"
    fi
    if [[ ! -f "$dir/lab.csv" ]]; then
        echo "== $c: YADE plays the laboratory (scale $scale, sigma3 3 and 9 MPa)"
        "$rockdem" synthesize "$dir/truth.toml" --engine yade --sigma3 3,9 --scale "$scale" \
            --rate 10 --seed "$seed" $cracks --out "$dir/lab.csv.part" --work "$dir/yade"
        mv "$dir/lab.csv.part" "$dir/lab.csv"
    fi
    settings=()
    if [[ $known == 1 && -n "$(known_block "$c")" ]]; then
        known_block "$c" > "$dir/known.toml"
        settings=(--candidate-settings "$dir/known.toml")
    fi
    echo "== $c: diagnose"
    "$rockdem" diagnose "$dir/model.toml" "$dir/lab.csv" --scale "$scale" --rate 10 \
        --packings "$packings" --evaluations "$evaluations" --finalists "$finalists" \
        --effect-sequence-evaluations "$sequence" --no-history "${settings[@]}" --out "$dir/diagnosis"
done

# The noise level of every case: rockdem's model of the truth (the base and the hidden effect at
# their true values) against YADE's curves on the same packings. No fit can be expected to beat
# it; it holds the packing scatter and the difference of the two engines' contact laws.
for c in $cases; do
    dir="$out/$c"
    [[ -f "$dir/lab.csv" && ! -f "$dir/truth-compare/replicates.json" ]] || continue
    echo "== $c: the truth in rockdem on $packings packings (noise level)"
    "$rockdem" compare "$dir/truth.toml" "$dir/lab.csv" --scale "$scale" --rate 10 \
        --packings "$packings" --no-history --out "$dir/truth-compare" > /dev/null
done

python3 - "$out" "$scale" "$packings" "$evaluations" "$sequence" "$finalists" "${cracks:-no}" "${cycles:-none}" $cases <<'PY'
import json, sys, pathlib
out = pathlib.Path(sys.argv[1]); scale, packings, evaluations, sequence, finalists = sys.argv[2:7]
cracks = "" if sys.argv[7] == "--cracks" else " --no-cracks"
cycles = "" if sys.argv[8] == "none" else f' --cycles "{sys.argv[8]}"'
cases = sys.argv[9:]
head = [f"# YADE JCFpm as the laboratory: scale {scale}, sigma3 3 and 9 MPa, 10/s, {packings} packings",
        "",
        f"`scripts/yade_laboratory.sh OUT --scale {scale} --packings {packings} --evaluations {evaluations} "
        f"--sequence {sequence} --finalists {finalists}{cracks}{cycles} --cases \"{' '.join(cases)}\"`; every case's truth, "
        "model, YADE curves and diagnosis are in its folder.",
        ""]
rows = head + ["| case | outcome | hidden effect's rank (finalists / screening) | misfit as given | re-calibrated | best candidate | truth in rockdem (noise level) | diagnosed ÷ noise |",
        "|---|---|---|---|---|---|---|---|"]
for c in cases:
    f = out / c / "diagnosis" / "diagnosis.json"
    if not f.exists():
        rows.append(f"| {c} | not run | | | | | | |")
        continue
    d = json.loads(f.read_text())
    o = d["outcome"]
    # "effect" is one kind, or for "not_told_apart" a list of kinds (the lowest misfit first).
    kinds = o.get("effect") or []
    kinds = [kinds] if isinstance(kinds, str) else kinds
    outcome = o["outcome"] + (f" ({', '.join(kinds)})" if kinds else "")
    fin = [x["kind"] for x in d["candidates"]]
    scr = [x["kind"] for x in d["screened"]]
    rank = lambda l: (str(l.index(c) + 1) if c in l else "–")
    ranks = f"{rank(fin)} / {rank(scr)}" if c not in ("clean", "mis_set") else "n/a"
    r = lambda x: f"{x['mean']:.4f} ± {x['sd']:.4f}"
    best = d["candidates"][0] if d["candidates"] else None
    best_s = f"{best['kind']} {r(best['fitted']['replicated'])}" if best else "–"
    # The diagnosed model: the named effect's fit, else the re-calibrated base.
    found = o["outcome"] in ("effect", "not_told_apart")
    named = [x for x in d["candidates"] if found and x["kind"] == kinds[0]]
    diagnosed = named[0]["fitted"]["replicated"] if named else d["recalibrated"]["replicated"]
    t = out / c / "truth-compare" / "replicates.json"
    noise = json.loads(t.read_text()) if t.exists() else None
    noise_s = r(noise) if noise else "not run"
    ratio = f"{diagnosed['mean'] / noise['mean']:.2f}" if noise and noise["mean"] > 0 else "–"
    rows.append(f"| {c} | {outcome} | {ranks} | {r(d['given'])} | {r(d['recalibrated']['replicated'])} | {best_s} | {noise_s} | {ratio} |")
(out / "matrix.md").write_text("\n".join(rows) + "\n")
print("\n".join(rows))
PY
