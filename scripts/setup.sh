#!/usr/bin/env bash
# Installs the system packages twinpick's tests and jobs use, on Debian, when they are missing.
#   pcl-tools: PCL's own command-line tools; the PCD round-trip test has PCL read our files.
#   mesa-vulkan-drivers: Mesa's software Vulkan (lavapipe), so the synthetic camera renders on
#     machines without a GPU; it brings the Vulkan loader (libvulkan1).
#   libopenni2-dev: OpenNI2, which the `openni2` feature (an Xtion as the cell's camera) links.
#   procps: pkill, with which the recording test stops the rerun viewer it started.
# Idempotent and quiet when everything is there. Needs root (or sudo) only to install.
set -euo pipefail

need=()
command -v pcl_convert_pcd_ascii_binary >/dev/null 2>&1 || need+=(pcl-tools)
ls /usr/share/vulkan/icd.d/lvp_icd.*.json >/dev/null 2>&1 || need+=(mesa-vulkan-drivers)
[[ -e /usr/include/openni2/OniCAPI.h ]] || need+=(libopenni2-dev)
command -v pkill >/dev/null 2>&1 || need+=(procps)

if ((${#need[@]})); then
  sudo=""
  [[ $(id -u) -eq 0 ]] || sudo="sudo"
  echo "setup: installing ${need[*]}" >&2
  $sudo apt-get update -q >/dev/null
  $sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${need[@]}" >/dev/null
fi
