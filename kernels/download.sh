#!/usr/bin/env bash
# Fetches the NAIF generic kernels aga uses (and optionally the Rosetta and Ulysses mission
# SPKs) into DIR. For a machine with internet access; the test suite never runs it.
#   usage: kernels/download.sh [DIR] [--missions]
set -euo pipefail

dir="kernels/data"
missions=0
for arg in "$@"; do
  case "$arg" in
    --missions) missions=1 ;;
    -h|--help) sed -n '2,4p' "$0"; exit 0 ;;
    *) dir="$arg" ;;
  esac
done
mkdir -p "$dir"

naif="https://naif.jpl.nasa.gov/pub/naif"
generic=(
  "$naif/generic_kernels/lsk/naif0012.tls"
  "$naif/generic_kernels/pck/pck00011.tpc"
  "$naif/generic_kernels/pck/gm_de440.tpc"
  "$naif/generic_kernels/spk/planets/de440s.bsp"
  "$naif/generic_kernels/spk/satellites/mar097.bsp"
)

fetch() {  # url -> $dir/basename, skipped when already present
  local url="$1" out="$dir/$(basename "$1")"
  if [[ -s "$out" ]]; then echo "have   $out"; return; fi
  echo "fetch  $url"
  curl -fL --retry 3 -o "$out.part" "$url"
  mv "$out.part" "$out"
}

for url in "${generic[@]}"; do fetch "$url"; done

if [[ $missions -eq 1 ]]; then
  # Mission archives version their files; list the folder and fetch the SPK covering the
  # swing-by (see kernels/README.md). Override with ROSETTA_SPK / ULYSSES_SPK (full URLs).
  rosetta_dir="https://spiftp.esac.esa.int/data/SPICE/ROSETTA/kernels/spk/"
  ulysses_dir="$naif/ULYSSES/kernels/spk/"
  for spec in "ROSETTA_SPK|$rosetta_dir|ORHR_" "ULYSSES_SPK|$ulysses_dir|ulysses"; do
    IFS='|' read -r var folder prefix <<<"$spec"
    url="${!var:-}"
    if [[ -z "$url" ]]; then
      name=$(curl -fsL "$folder" | grep -oiE "href=\"${prefix}[^\"]*\.bsp\"" | sed -E 's/^href="//I; s/"$//' | sort | tail -1 || true)
      if [[ -z "$name" ]]; then
        echo "could not find a ${prefix}*.bsp in $folder; set $var to the file's URL" >&2
        continue
      fi
      url="$folder$name"
    fi
    fetch "$url"
  done
fi

echo "done: kernels in $dir"
echo "meta-kernel: sed \"s|@KERNELS_DIR@|$(cd "$dir" && pwd)|\" kernels/meta.tm.template > $dir/aga.tm"
