#!/usr/bin/env bash
# Renders a recording in the real Rerun web viewer and saves a screenshot, so that the
# The picture of the viewer (README, docs/viewer-fig1a.png) is remade after any change to the layout:
#
#   scripts/viewer-screenshot.sh recordings/fig1a.rrd docs/viewer-fig1a.png [seconds]
#
# Needs rerun-sdk==0.36.3 (`rerun --serve-web`, the viewer itself), Debian's chromium and
# Node.js; playwright-core (which drives Chromium) is installed on first use into
# ~/.cache/shepherd-screenshot. Everything listens on loopback only.
set -euo pipefail
rec=$(realpath "$1")
out=$(realpath -m "$2")
wait_s=${3:-30}
here=$(cd "$(dirname "$0")" && pwd)
cache=${XDG_CACHE_HOME:-$HOME/.cache}/shepherd-screenshot
if [ ! -d "$cache/node_modules/playwright-core" ]; then
  mkdir -p "$cache"
  npm install --silent --prefix "$cache" playwright-core@1 >/dev/null
fi
free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
web=$(free_port)
grpc=$(free_port)
log=$(mktemp)
rerun --serve-web --bind 127.0.0.1 --web-viewer-port "$web" --port "$grpc" "$rec" >"$log" 2>&1 &
server=$!
# `rerun` is a Python entry point that starts the viewer binary as its child: stop both.
trap 'pkill -P $server 2>/dev/null || true; kill $server 2>/dev/null || true; rm -f "$log"' EXIT
for _ in $(seq 1 100); do
  curl -sf -o /dev/null "http://127.0.0.1:$web/" && break
  sleep 0.2
done
url="http://127.0.0.1:$web/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A$grpc%2Fproxy"
NODE_PATH="$cache/node_modules" node "$here/viewer-screenshot.js" "$url" "$out" $((wait_s * 1000))
echo "wrote $out"
