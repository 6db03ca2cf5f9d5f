#!/usr/bin/env bash
# The README's gallery (issue 13): real DEMs with and without each picture
# option, each image written to docs/gallery/ at 640x360, and every option's
# frame time on and off on the same frame, ROUNDS rounds alternating, the
# median of each round's median of FRAMES frames (PoCL's default device).
# Prints a markdown table (the option, the command, frame ms off, on, on/off).
#   usage: bench/gallery.sh [BUILD_DIR]   (env: TERRABOX_DATA, ROUNDS=3, FRAMES=3)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build=${1:-$here/../build}
data=${TERRABOX_DATA:-$here/../../shared/data}
rounds=${ROUNDS:-3}
frames=${FRAMES:-3}
out=$here/../docs/gallery
mkdir -p "$out"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
median() { sort -g | awk '{v[NR] = $1} END {print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2}'; }
field() { python3 -c "import json, sys; print(json.load(sys.stdin)['$1'])"; }
size="--size 640x360"
sierra="$data/derived/sierra_4096.tif --sx 73.4 --sy 92.6 --sz 1 --eye 230000,8000,5000 --at 140000,200000,3000 --fov 60"
# name | DEM and camera | the option(s) | what the picture shows
entries=(
  "everest-voids|$data/osgearth/mt_everest_90m.tif|--fill-voids --fill-smooth 2|the Everest GeoTIFF's voids as holes, then filled"
  "sierra-shadows|$sierra --sun-altitude 10 --sun-azimuth 250|--shadows|sierra_4096's low view at a 10 degree sun, without and with cast shadows"
  "hgt-ramp|$data/pyhgtmap/N43E006.hgt|--color-ramp elevation --water-level 150|N43E006.hgt in the default colours, then the elevation ramp with water at 150 m"
  "puget-texture|$data/puget_sound/ps_height_1k.png|--texture $data/puget_sound/ps_texture_1k.png|Puget Sound (its sz chosen from the relief), then with its texture"
  "hgt-flat|$data/pyhgtmap/N43E006.hgt --eye 20000,8000,2500 --at 40000,40000,500 --fov 50|--shading flat|N43E006.hgt up close: smooth shading (the default), then flat (each cell's own patch)"
  "sierra-fog|$sierra|--fog 40000|sierra_4096's low view, then with fog halving the contrast every 40 km"
  "sierra-ao|$sierra --sun-altitude 30|--ao 16|sierra_4096's low view, then with ambient occlusion (16 rays per hit, the default radius: 11.9 km)"
)
[ -n "${GALLERY_EXTRA:-}" ] && while IFS= read -r e; do [ -n "$e" ] && entries+=("$e"); done <<< "$GALLERY_EXTRA"
echo "| picture | command (the option in bold) | off ms | on ms | on / off |"
echo "|---|---|---:|---:|---:|"
for e in "${entries[@]}"; do
    IFS='|' read -r name base opt what <<< "$e"
    [ -e "${base%% *}" ] || { echo "gallery: ${base%% *} not found (set TERRABOX_DATA)" >&2; exit 1; }
    : > "$tmp/off"; : > "$tmp/on"
    for ((i = 1; i <= rounds; i++)); do
        # shellcheck disable=SC2086
        "$build/terrabox" render $base $size --frames "$frames" --stats -q -o "$out/$name-off.png" | field frame_ms >> "$tmp/off"
        # shellcheck disable=SC2086
        "$build/terrabox" render $base $size $opt --frames "$frames" --stats -q -o "$out/$name-on.png" | field frame_ms >> "$tmp/on"
    done
    off=$(median < "$tmp/off"); on=$(median < "$tmp/on")
    shown=${base//$data/..\/shared\/data}
    opt_shown=${opt//$data/..\/shared\/data}
    awk -v n="$name" -v w="$what" -v b="$shown" -v o="$opt_shown" -v f="$off" -v g="$on" 'BEGIN {
        printf "| %s (`%s-off.png`, `%s-on.png`) | `terrabox render %s --size 640x360` **`%s`** | %.1f | %.1f | %.2f |\n",
               w, n, n, b, o, f, g, g / f }'
done
