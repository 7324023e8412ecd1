#!/usr/bin/env bash
# The README's main job, on the built-in simulated camera: see README "Quick start".
# Usage: deploy/demo.sh BUILD_DIR
set -euo pipefail
build=${1:?usage: demo.sh BUILD_DIR}
"$build/daemon/armcap/armcap" --version
"$build/daemon/armcap/armcap" --help
