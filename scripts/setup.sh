#!/usr/bin/env bash
# Installs what the tests need beyond the Rust toolchain: the software Vulkan driver
# (Mesa's lavapipe, package mesa-vulkan-drivers) so the WGSL shaders run on the CPU where
# there is no GPU. Idempotent; needs root or sudo to install, and says so otherwise.
set -euo pipefail

have_vulkan_icd() {
  for f in /usr/share/vulkan/icd.d/*.json /etc/vulkan/icd.d/*.json; do
    [ -e "$f" ] && return 0
  done
  return 1
}

# (grep without -q reads all of ldconfig's output: with pipefail, an early exit would
# fail the pipeline on SIGPIPE.)
if have_vulkan_icd && ldconfig -p 2>/dev/null | grep libvulkan.so.1 >/dev/null; then
  exit 0
fi

if ! command -v apt-get >/dev/null 2>&1; then
  echo "setup: no apt-get here; install a Vulkan driver (Mesa lavapipe) and the Vulkan loader yourself" >&2
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1; then SUDO="sudo"; else
    echo "setup: not root and no sudo: cannot install mesa-vulkan-drivers; GPU tests will skip (or fail with FORMCAGE_REQUIRE_GPU=1)" >&2
    exit 0
  fi
fi

echo "setup: installing mesa-vulkan-drivers and libvulkan1 (software Vulkan: lavapipe)" >&2
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq >/dev/null || true
$SUDO apt-get install -y -qq --no-install-recommends mesa-vulkan-drivers libvulkan1 >/dev/null
