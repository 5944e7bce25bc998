#!/usr/bin/env bash
# The glTF exports checked by tools nobody here wrote (issue 25): every
# fixture exported with `mokey export --json` (the default request: the
# near-optimum at 5 %, cubic recovery, CUBICSPLINE channels with fitted
# tangents; each fixture also with linear recovery, LINEAR channels; each
# BVH also with slerp, as the joint tree with rotation channels; each TRC
# and C3D also with per-channel keys, cubic and linear; and compact, with
# --compress: the default request, per-channel linear keys, a BVH's slerp;
# a BVH's joints each with their own keys, slerp and cubic; and
# per-channel keys shared where that pays, --share-keys, linear on markers
# and cubic at 2 % on a skeleton),
# then
#   - the Khronos glTF-Validator (npm gltf-validator, pinned) must report
#     no error;
#   - three.js (npm three, pinned: GLTFLoader, AnimationMixer and its own
#     LINEAR and CUBICSPLINE interpolants, slerp on rotations, its
#     MeshoptDecoder for EXT_meshopt_compression) plays each asset at every
#     source frame, and the
#     error of what it plays against the source (the source as `mokey
#     convert` writes it to TRC, gaps kept) must equal the mean_error_mm
#     Mokey reported, within 0.01 mm.
# Also prints each asset's size against its source's. Installs the two npm
# packages into target/tools/gltf when missing.
#
#   scripts/gltf-check.sh
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v node >/dev/null || ! command -v npm >/dev/null; then
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq nodejs npm >/dev/null
fi
tools=target/tools/gltf
if [ ! -d "$tools/node_modules/three" ] || [ ! -d "$tools/node_modules/gltf-validator" ]; then
  mkdir -p "$tools"
  npm install --silent --no-audit --no-fund --prefix "$tools" gltf-validator@2.0.0-dev.3.10 three@0.187.0
fi
cargo build --release -p mokey-cli --locked --quiet
mokey=target/release/mokey
out=target/gltf-check
rm -rf "$out"
mkdir -p "$out"
manifest="$out/manifest.json"
larger=0
echo "[" >"$manifest"
sep=""
while read -r f; do
  s=$(echo "${f#tests/fixtures/}" | tr '/' '_')
  ext=glb
  # One asset of each kind as .gltf (JSON, the buffer as a data URI).
  case "$f" in *walk_free_01.trc | *mass-snu/walk.bvh) ext=gltf ;; esac
  "$mokey" export --json "$f" "$out/$s.$ext" >"$out/$s.json" 2>/dev/null
  "$mokey" convert "$f" "$out/$s.source.trc" >/dev/null 2>&1
  src=$(stat -c %s "$f")
  asset=$(stat -c %s "$out/$s.$ext")
  printf '%s: %s bytes, %.1f%% of the source (%s bytes)\n' "$f" "$asset" \
    "$(python3 -c "print(100 * $asset / $src)")" "$src"
  printf '%s{"glb": "%s", "report": "%s", "source": "%s"}\n' "$sep" "$out/$s.$ext" \
    "$out/$s.json" "$out/$s.source.trc" >>"$manifest"
  sep=","
  # Linear recovery: LINEAR translation channels.
  "$mokey" export --json --recovery linear "$f" "$out/$s.linear.glb" >"$out/$s.linear.json" 2>/dev/null
  linear=$(stat -c %s "$out/$s.linear.glb")
  printf '%s (linear): %s bytes, %.1f%% of the source\n' "$f" "$linear" \
    "$(python3 -c "print(100 * $linear / $src)")"
  printf ',{"glb": "%s", "report": "%s", "source": "%s"}\n' "$out/$s.linear.glb" \
    "$out/$s.linear.json" "$out/$s.source.trc" >>"$manifest"
  # Compact (--compress): translations on a 0.01 mm grid, the animation's
  # views through meshoptimizer's codec.
  "$mokey" export --json --compress "$f" "$out/$s.compressed.glb" >"$out/$s.compressed.json" 2>/dev/null
  compressed=$(stat -c %s "$out/$s.compressed.glb")
  printf '%s (--compress): %s bytes, %.1f%% of the source, %.2fx the plain asset\n' "$f" "$compressed" \
    "$(python3 -c "print(100 * $compressed / $src)")" "$(python3 -c "print($compressed / $asset)")"
  if [ "$compressed" -gt "$asset" ]; then
    echo "FAIL $f: --compress wrote a larger file than the plain export" >&2
    larger=1
  fi
  printf ',{"glb": "%s", "report": "%s", "source": "%s"}\n' "$out/$s.compressed.glb" \
    "$out/$s.compressed.json" "$out/$s.source.trc" >>"$manifest"
  # Per-channel keys (each marker its own key times), cubic and linear.
  case "$f" in
    *.trc | *.c3d)
      for r in cubic linear; do
        "$mokey" export --json --per-channel --recovery "$r" "$f" "$out/$s.channels-$r.glb" \
          >"$out/$s.channels-$r.json" 2>/dev/null
        printf ',{"glb": "%s", "report": "%s", "source": "%s"}\n' "$out/$s.channels-$r.glb" \
          "$out/$s.channels-$r.json" "$out/$s.source.trc" >>"$manifest"
      done
      # Keys shared across the markers that move together (--share-keys):
      # one input accessor per set of key times.
      "$mokey" export --json --per-channel --share-keys --recovery linear "$f" \
        "$out/$s.channels-shared.glb" >"$out/$s.channels-shared.json" 2>/dev/null
      printf ',{"glb": "%s", "report": "%s", "source": "%s"}\n' "$out/$s.channels-shared.glb" \
        "$out/$s.channels-shared.json" "$out/$s.source.trc" >>"$manifest"
      "$mokey" export --json --per-channel --recovery linear --compress "$f" \
        "$out/$s.channels-linear-compressed.glb" >"$out/$s.channels-linear-compressed.json" 2>/dev/null
      printf ',{"glb": "%s", "report": "%s", "source": "%s"}\n' "$out/$s.channels-linear-compressed.glb" \
        "$out/$s.channels-linear-compressed.json" "$out/$s.source.trc" >>"$manifest"
      ;;
  esac
  # A skeleton's slerp recovery: the joint tree with rotation channels.
  case "$f" in
    *.bvh)
      "$mokey" export --json --recovery slerp "$f" "$out/$s.slerp.glb" >"$out/$s.slerp.json" 2>/dev/null
      printf ',{"glb": "%s", "report": "%s", "source": "%s"}\n' "$out/$s.slerp.glb" \
        "$out/$s.slerp.json" "$out/$s.source.trc" >>"$manifest"
      # Each joint its own keys (per-channel), slerp and cubic.
      for r in slerp cubic; do
        "$mokey" export --json --per-channel --recovery "$r" "$f" "$out/$s.joints-$r.glb" \
          >"$out/$s.joints-$r.json" 2>/dev/null
        printf ',{"glb": "%s", "report": "%s", "source": "%s"}\n' "$out/$s.joints-$r.glb" \
          "$out/$s.joints-$r.json" "$out/$s.source.trc" >>"$manifest"
      done
      "$mokey" export --json --per-channel --share-keys --recovery cubic --rate 0.02 "$f" \
        "$out/$s.joints-shared.glb" >"$out/$s.joints-shared.json" 2>/dev/null
      printf ',{"glb": "%s", "report": "%s", "source": "%s"}\n' "$out/$s.joints-shared.glb" \
        "$out/$s.joints-shared.json" "$out/$s.source.trc" >>"$manifest"

      "$mokey" export --json --recovery slerp --compress "$f" "$out/$s.slerp-compressed.glb" \
        >"$out/$s.slerp-compressed.json" 2>/dev/null
      printf ',{"glb": "%s", "report": "%s", "source": "%s"}\n' "$out/$s.slerp-compressed.glb" \
        "$out/$s.slerp-compressed.json" "$out/$s.source.trc" >>"$manifest"
      ;;
  esac
done < <(find tests/fixtures -type f \( -name '*.trc' -o -name '*.c3d' -o -name '*.bvh' \) | sort)
echo "]" >>"$manifest"
GLTF_TOOLS="$PWD/$tools" node scripts/gltf-check.mjs "$manifest"
[ "$larger" -eq 0 ]
