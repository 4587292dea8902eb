#!/usr/bin/env bash
# Installs what kt needs beyond a Rust toolchain: Mesa's software renderers, for machines
# without a GPU, and the Python MCAP reader the tests compare against. Safe to run again.
set -euo pipefail
if command -v apt-get >/dev/null 2>&1; then
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq || echo "setup.sh: apt-get update failed; trying the install with the package lists there are" >&2
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends \
    mesa-vulkan-drivers libvulkan1 libegl1 libegl-mesa0 libgl1-mesa-dri libgbm1 fonts-dejavu-core
else
  echo "setup.sh: no apt-get; install Mesa's Vulkan driver (lavapipe) with your package manager" >&2
fi
# The reference Python MCAP reader and a standard URDF parser (yourdfpy), which the test
# suite cross-checks demo files and scene URDFs against.
if command -v python3 >/dev/null 2>&1; then
  python3 -m pip install --quiet --disable-pip-version-check mcap==1.6.0 yourdfpy==0.0.60 2>&1 | grep -v "Running pip as the 'root' user" || true
fi
command -v cargo >/dev/null || { echo "setup.sh: install a Rust toolchain (https://rustup.rs) first" >&2; exit 1; }
cargo build --release
