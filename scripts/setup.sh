#!/usr/bin/env bash
# Installs what rockdem's tests and cross-validation need on a Debian machine: YADE and LIGGGHTS
# (Debian packages). Safe to run repeatedly; does nothing when both are present.
set -euo pipefail
need=()
command -v yade >/dev/null 2>&1 || need+=(yade)
command -v liggghts >/dev/null 2>&1 || need+=(liggghts)
if [ ${#need[@]} -gt 0 ]; then
  echo "setup: installing ${need[*]} (apt-get)" >&2
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq || true
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${need[@]}" >/dev/null
fi
command -v yade >/dev/null && command -v liggghts >/dev/null
