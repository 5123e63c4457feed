#!/usr/bin/env bash
# gallery.sh — renders every examples/*.bump to docs/gallery/NAME.png on a
# sphere (512×512) with `wrinkle preview`, for the README's material gallery.
#
# Usage: scripts/gallery.sh [NAME…]   (no names: every example)
# Run from anywhere; paths are relative to the repository root. Per-material
# preview flags, if one ever needs them, go in `extra_flags` below (none do:
# the preview's sphere repeats the texture 2×1, so a tile stays square).
# Stops at the first failing render.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
mkdir -p docs/gallery

extra_flags() {
    case "$1" in
        *) echo "" ;;
    esac
}

if [ "$#" -gt 0 ]; then
    names=("$@")
else
    names=()
    for f in examples/*.bump; do
        names+=("$(basename "$f" .bump)")
    done
fi

for name in "${names[@]}"; do
    src="examples/$name.bump"
    out="docs/gallery/$name.png"
    [ -f "$src" ] || { echo "gallery.sh: no such example: $src" >&2; exit 1; }
    echo "rendering $src -> $out"
    start=$(date +%s)
    # shellcheck disable=SC2046 # the extra flags are meant to split into words
    cargo run --release --quiet -- preview "$src" -o "$out" --shape sphere --size 512x512 $(extra_flags "$name")
    echo "  $(( $(date +%s) - start )) s"
done
echo "gallery.sh: rendered ${#names[@]} example(s) into docs/gallery/"
