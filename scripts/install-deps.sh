#!/usr/bin/env bash
# Installs the Debian packages the project needs that a bare machine lacks.
#   scripts/install-deps.sh build     what building and testing need (used by .ci/run and the
#                                     Dockerfile's build stage)
#   scripts/install-deps.sh runtime   what the release binary needs at run time (the Dockerfile's
#                                     runtime stage)
#   scripts/install-deps.sh browser   Chromium and ChromeDriver, for the dashboard's browser test
#   scripts/install-deps.sh node      Node.js and npm, for the TypeScript client example (skipped
#                                     when a `node` and an `npm` are on PATH, whatever their source)
# Installs only what is missing, so a second run does nothing.
set -euo pipefail

# clarabel's PSD cone (the sdp method) links Debian's OpenBLAS; .cargo/config.toml tells cargo to
# use it instead of building OpenBLAS from a download.
case "${1:-build}" in
  build) packages=(curl ca-certificates libopenblas-dev) ;;
  runtime) packages=(curl ca-certificates libopenblas0-pthread libgfortran5) ;;
  browser) packages=(chromium chromium-driver) ;;
  node)
    packages=(nodejs npm)
    if command -v node >/dev/null 2>&1 && command -v npm >/dev/null 2>&1; then packages=(); fi
    ;;
  *) echo "usage: $0 build|runtime|browser|node" >&2; exit 2 ;;
esac

missing=()
for p in "${packages[@]+"${packages[@]}"}"; do
  dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  sudo=""
  [ "$(id -u)" -eq 0 ] || sudo="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $sudo apt-get update -qq
  $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

if [ "${1:-build}" = build ] && ! command -v cargo >/dev/null 2>&1; then
  echo "cargo is not installed: install a Rust toolchain, 1.89 or newer (rustup)" >&2
  exit 1
fi
