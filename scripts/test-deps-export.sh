#!/usr/bin/env bash
# Installs what the export tests need to run against real clients:
#   * Node packages (gltf-validator, three, esbuild, playwright-core, pngjs) from
#     tests/node/package-lock.json
#   * Debian `chromium` (headless, SwiftShader WebGL) for the viewer screenshot.
# Idempotent: a second run only checks and returns (well under a second).
# Without root or network it says what is missing; the tests then print SKIPPED.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
node_dir="$here/tests/node"

if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq nodejs npm
  else
    echo "test-deps-export: node/npm missing and cannot apt-get install them" >&2
  fi
fi

if command -v npm >/dev/null 2>&1; then
  stamp="$node_dir/node_modules/.bridgerecon-lock"
  if [ ! -f "$stamp" ] || ! cmp -s "$node_dir/package-lock.json" "$stamp"; then
    npm ci --prefix "$node_dir" --no-audit --no-fund --loglevel=error
    cp "$node_dir/package-lock.json" "$stamp"
  fi
fi

if ! command -v chromium >/dev/null 2>&1 && [ ! -x /usr/bin/chromium ]; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium && apt-get clean
  else
    echo "test-deps-export: chromium missing and cannot apt-get install it" >&2
  fi
fi
echo "test-deps-export: node $(node --version 2>/dev/null || echo missing)," \
  "chromium $( (chromium --version 2>/dev/null || echo missing) | head -1)"
