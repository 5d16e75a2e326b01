#!/usr/bin/env bash
# The cost of a feature a scene does not use, in instructions (issue 16, item 3): the Cornell
# box of experiments/cornell_box.yaml at 32 × 32 px, 16 spp, 16 bins, rendered by the
# photomatch binary under valgrind's callgrind, plain and with a dispersive BK7 glass declared
# on no shape. Instruction counts repeat exactly for the same binary and inputs, whatever else
# the machine is doing, so a difference of zero is measured, not hoped for under timing noise
# (benches/render.rs times the same comparison in seconds). Prints a Markdown table: the
# whole process and the render (the inclusive count of render::image::dispatch), and whether
# the two EXRs are the same bytes.
#
# Usage: bench/unused_feature.sh [PHOTOMATCH_BINARY]   (default target/release/photomatch)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bin=${1:-$root/target/release/photomatch}
command -v valgrind >/dev/null || { echo "valgrind not installed (Debian: apt-get install valgrind): no instruction counts"; exit 0; }
[ -x "$bin" ] || { echo "$bin: not built; run make build" >&2; exit 1; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
sed -e "s#\.\./data/#$root/data/#g" -e 's/resolution: \[256, 256\]/resolution: [32, 32]/' -e 's/spp: 256/spp: 16/' \
    -e 's/spectral: {auto: .*}/spectral: {bins: {count: 16, lo_nm: 400, hi_nm: 700}}/' "$root/experiments/cornell_box.yaml" > "$work/plain.yaml"
sed -e 's/^    green: {lambertian: {reflectance: green}}$/&\n    unused_glass: {glass: {ior: {sellmeier: bk7}}}/' "$work/plain.yaml" > "$work/glass.yaml"
grep -q unused_glass "$work/glass.yaml" || { echo "experiments/cornell_box.yaml changed: the glass could not be declared" >&2; exit 1; }
grep -q 'resolution: \[32, 32\]' "$work/plain.yaml" || { echo "experiments/cornell_box.yaml changed its render section" >&2; exit 1; }
echo
echo "Cost of what a scene does not use, in instructions (callgrind): Cornell box 32×32, 16 spp, 16 bins, one thread"
echo "| scene | instructions, whole run | instructions, render | render ratio to the plain box | EXR |"
echo "|---|---|---|---|---|"
declare -A total render exr
for m in plain glass; do
  valgrind --tool=callgrind --callgrind-out-file="$work/cg.$m" "$bin" run -q -j 1 --cache "$work/cache-$m" --reports "$work/reports-$m" "$work/$m.yaml" > "$work/log.$m" 2>&1 \
    || { cat "$work/log.$m" >&2; exit 1; }
  total[$m]=$(sed -n 's/.*Collected : \([0-9]*\).*/\1/p' "$work/log.$m")
  render[$m]=$(callgrind_annotate --inclusive=yes "$work/cg.$m" | sed -n 's/^ *\([0-9,]*\) .*render::image::dispatch \[.*/\1/p' | head -1 | tr -d ,)
  exr[$m]=$(find "$work/cache-$m/objects" -type f -exec sh -c 'head -c 4 "$1" | od -An -tx1 | grep -q "76 2f 31 01" && sha256sum "$1" | cut -c1-16' _ {} \;)
done
for m in plain glass; do
  what=$([ $m = plain ] && echo "Cornell box" || echo "Cornell box + unused dispersive glass declared")
  same=$([ "${exr[$m]}" = "${exr[plain]}" ] && echo "same bytes" || echo "differs")
  echo "| $what | ${total[$m]} | ${render[$m]} | $(python3 -c "print(f'{${render[$m]}/${render[plain]}:.6f}')") | $same |"
done
