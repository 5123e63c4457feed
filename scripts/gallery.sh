#!/usr/bin/env bash
# gallery.sh — renders every examples/*.bump to docs/gallery/NAME.png on a
# sphere with `wrinkle preview`, for the README's material gallery.
#
# Usage: scripts/gallery.sh [NAME…]   (no names: every example)
# GALLERY_SIZE (default 256, so the committed PNGs stay small) sets the
# side in pixels; WRINKLE names a prebuilt binary instead of `cargo run`.
# Run from anywhere; paths are relative to the repository root. The preview
# sphere repeats the texture 2×1 (a tile stays square) and faces the camera
# with u = 1, so a material with one feature centred on the unit plane moves
# it there with a per-material flag in `extra_flags` below.
# Stops at the first failing render.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
mkdir -p docs/gallery
size="${GALLERY_SIZE:-256}"
if [ -n "${WRINKLE:-}" ]; then
    wrinkle=("$WRINKLE")
else
    wrinkle=(cargo run --release --quiet --)
fi

extra_flags() {
    case "$1" in
        wood_rings) echo "--param centre=1.0" ;; # the log's axis in front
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
    "${wrinkle[@]}" preview "$src" -o "$out" --shape sphere --size "${size}x${size}" --quiet $(extra_flags "$name")
    echo "  $(( $(date +%s) - start )) s"
done
echo "gallery.sh: rendered ${#names[@]} example(s) into docs/gallery/"
