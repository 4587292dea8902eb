#!/usr/bin/env bash
# Installs what kt and its tests need beyond a Rust toolchain: Mesa's software renderers, for
# machines without a GPU, and the Python packages the tests compare against; then builds kt.
# Safe to run again.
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
if ! command -v python3 >/dev/null 2>&1; then
  echo "setup.sh: no python3; the tests that cross-check demo files and URDFs need it" >&2
elif ! python3 -m pip install --quiet --disable-pip-version-check --root-user-action=ignore mcap==1.6.0 yourdfpy==0.0.60; then
  echo "setup.sh: pip could not install mcap and yourdfpy; the tests that cross-check demo files and URDFs will fail" >&2
fi
command -v cargo >/dev/null || { echo "setup.sh: install a Rust toolchain (https://rustup.rs) first" >&2; exit 1; }
cargo build --release
