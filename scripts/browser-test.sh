#!/usr/bin/env bash
# Builds the web app, serves it on 127.0.0.1 and runs the real browser test
# (scripts/browser-test.mjs) in Debian's chromium through playwright-core.
# The screenshot is kept in target/ci-artifacts/app.png; it must not be
# blank. Installs chromium, imagemagick and playwright-core when missing.
#
#   scripts/browser-test.sh [FILE...]   drop each FILE (default: a small
#                                       walk, the fixtures' longest take and
#                                       a 12 000-frame take tiled from a
#                                       real one); the log gives the time
#                                       from each drop to its key frames,
#                                       and the native CLI's time for the
#                                       same request in the same run
set -euo pipefail
cd "$(dirname "$0")/.."

need=()
command -v chromium >/dev/null || need+=(chromium)
# A real ImageMagick: some machines have a `convert` that only stands in.
convert -version 2>/dev/null | grep -q ImageMagick || need+=(imagemagick)
command -v node >/dev/null || need+=(nodejs npm)
if [ ${#need[@]} -gt 0 ]; then
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}" >/dev/null
fi
node_dir=target/tools/node
if [ ! -d "$node_dir/node_modules/playwright-core" ]; then
  mkdir -p "$node_dir"
  npm install --silent --prefix "$node_dir" playwright-core@1.66.0
fi

scripts/web.sh build

# The files to drop, and the native time of the same work (the CLI's
# default request is the app's: the near-optimum at 5 %, cubic).
cargo build --release -p mokey-cli --locked --quiet
mokey=target/release/mokey
work=target/browser-test
mkdir -p "$work"
if [ $# -gt 0 ]; then
  drops=("$@")
else
  longest=$(python3 - "$mokey" <<'PY'
import glob, json, subprocess, sys
best = (0, "")
for f in sorted(glob.glob("tests/fixtures/*/*")):
    if not f.endswith((".trc", ".c3d", ".bvh", ".htr")):
        continue
    r = subprocess.run([sys.argv[1], "info", f, "--json"], capture_output=True, text=True)
    if r.returncode == 0:
        best = max(best, (json.loads(r.stdout)["frames"], f))
print(best[1])
PY
)
  # A real take tiled to 12 000 frames (synthetic by construction: eight
  # copies of bmc/static_run.trc one after another, frames renumbered).
  tiled=$work/static_run_x8.trc
  python3 - "$tiled" <<'PY'
import sys
lines = open("tests/fixtures/bmc/static_run.trc", newline="").read().split("\n")
head, rows = lines[:5], [l for l in lines[5:] if l.split("\t")[0].strip().isdigit()]
rate, copies = 150.0, 8
fields = head[2].split("\t")
fields[2] = fields[7] = str(len(rows) * copies)
head[2] = "\t".join(fields)
out = head + [""]
for k in range(copies):
    for r in rows:
        f = r.split("\t")
        n = k * len(rows) + int(f[0])
        f[0], f[1] = str(n), f"{(n - 1) / rate:.5f}"
        out.append("\t".join(f))
open(sys.argv[1], "w", newline="").write("\n".join(out) + "\n")
PY
  drops=(tests/fixtures/opensim-core/walk_free_01.trc "$longest" "$tiled")
fi
for f in "${drops[@]}"; do
  t0=$(date +%s%N)
  json=$("$mokey" extract "$f" --json 2>/dev/null)
  t1=$(date +%s%N)
  python3 - "$json" "$f" "$((t1 - t0))" <<'PY'
import json, sys
o = json.loads(sys.argv[1])
print(f"native: {sys.argv[2]}: {o['frames']} frames, {len(o['keyframes'])} key frames in "
      f"{int(sys.argv[3]) / 1e6:.0f} ms (the CLI process; the request alone {o['elapsed_ms']:.0f} ms)")
PY
done

port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
python3 -m http.server --bind 127.0.0.1 --directory dist "$port" >/dev/null 2>&1 &
server=$!
trap 'kill $server 2>/dev/null || true' EXIT
sleep 1

mkdir -p target/ci-artifacts
shot=target/ci-artifacts/app.png
PLAYWRIGHT_CORE="$PWD/$node_dir/node_modules/playwright-core" \
  node scripts/browser-test.mjs "http://127.0.0.1:$port/" "$shot" "${drops[@]}"

# Not blank: the screenshot's grey levels must vary.
spread=$(convert "$shot" -colorspace gray -format "%[fx:standard_deviation]" info:)
echo "screenshot grey-level standard deviation: $spread"
python3 -c "import sys; sys.exit(0 if float('$spread') > 0.02 else 1)" || {
  echo "the screenshot is blank"; exit 1; }
