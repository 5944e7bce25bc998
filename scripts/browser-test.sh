#!/usr/bin/env bash
# Builds the web app, serves it on 127.0.0.1 and runs the real browser test
# (scripts/browser-test.mjs) in Debian's chromium through playwright-core.
# The screenshot is kept in target/ci-artifacts/app.png; it must not be
# blank. Installs chromium, imagemagick and playwright-core when missing.
#
#   scripts/browser-test.sh [FILE]   drop FILE (default walk_free_01.trc);
#                                    the log gives the time from the drop
#                                    to its computed key frames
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
port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
python3 -m http.server --bind 127.0.0.1 --directory dist "$port" >/dev/null 2>&1 &
server=$!
trap 'kill $server 2>/dev/null || true' EXIT
sleep 1

mkdir -p target/ci-artifacts
shot=target/ci-artifacts/app.png
PLAYWRIGHT_CORE="$PWD/$node_dir/node_modules/playwright-core" \
  node scripts/browser-test.mjs "http://127.0.0.1:$port/" \
  "${1:-tests/fixtures/opensim-core/walk_free_01.trc}" "$shot"

# Not blank: the screenshot's grey levels must vary.
spread=$(convert "$shot" -colorspace gray -format "%[fx:standard_deviation]" info:)
echo "screenshot grey-level standard deviation: $spread"
python3 -c "import sys; sys.exit(0 if float('$spread') > 0.02 else 1)" || {
  echo "the screenshot is blank"; exit 1; }
