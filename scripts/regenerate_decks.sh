#!/usr/bin/env bash
# Regenerates the stored YADE and LIGGGHTS decks of the paper's GPM and HPM specimens, full size and
# reduced (scale 0.5), from the cross-validation configs in src/decks/configs/:
#
#   yade_scripts/{gpm,gpm-s0.5,hpm,hpm-s0.5}/      triax.py spheres.txt bonds.txt deck.json
#   liggghts_inputs/{gpm,gpm-s0.5,hpm,hpm-s0.5}/   triax.in spheres.data mesh_*.stl deck.json
#
# Each specimen is generated once (rockdem genesis, as `rockdem run` does) and both decks are written
# from it, so the YADE and LIGGGHTS decks of one folder name load the identical sphere set.
#
#   scripts/regenerate_decks.sh            # all eight decks (the full-size specimens take ~20 s each)
#   scripts/regenerate_decks.sh --reduced  # only the scale-0.5 decks
#
# Run a deck from its folder with the command in its header (or in deck.json), e.g.
#   (cd yade_scripts/gpm-s0.5 && yade -n -x -j1 triax.py > yade.log 2>&1)
#   (cd liggghts_inputs/gpm-s0.5 && liggghts -echo none -in triax.in -log log.liggghts > liggghts.log 2>&1)
# or let rockdem run and compare everything: rockdem crossval src/decks/configs/crossval-gpm.toml --scale 0.5
set -euo pipefail
cd "$(dirname "$0")/.."

scales=("1.0" "0.5")
if [[ "${1:-}" == "--reduced" ]]; then
    scales=("0.5")
fi

cargo build --release --quiet
bin="${CARGO_TARGET_DIR:-target}/release/rockdem"
[[ -x "$bin" ]] || { echo "regenerate_decks: $bin not found after cargo build" >&2; exit 1; }

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

for kind in gpm hpm; do
    config="src/decks/configs/crossval-$kind.toml"
    for scale in "${scales[@]}"; do
        if [[ "$scale" == "1.0" ]]; then name="$kind"; else name="$kind-s$scale"; fi
        echo "== $name (scale $scale, $config)" >&2
        spec="$tmp/$name-specimen"
        rm -rf "yade_scripts/$name" "liggghts_inputs/$name"
        "$bin" deck --engine yade "$config" --scale "$scale" --name "crossval-$name" \
            --out "yade_scripts/$name" --write-specimen "$spec" >/dev/null
        "$bin" deck --engine liggghts "$config" --scale "$scale" --name "crossval-$name" \
            --specimen "$spec" --out "liggghts_inputs/$name" >/dev/null
    done
done
echo "decks written to yade_scripts/ and liggghts_inputs/" >&2
