#!/usr/bin/env bash
# Installs what delight needs on Debian 12, idempotently: Debian packages (apt-get) and a Python
# venv (.venv) with mitsuba + numpy. Fast when everything is already present.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

debs=(build-essential cmake pkg-config git ca-certificates
      libembree-dev libtbb-dev libopenimageio-dev openimageio-tools libpugixml-dev
      libassimp-dev libtinyobjloader-dev libcli11-dev nlohmann-json3-dev libfmt-dev libspdlog-dev
      libgtest-dev libgmock-dev libbenchmark-dev libopencv-dev zlib1g-dev
      python3 python3-venv python3-pip
      # Dr.Jit's LLVM backend (llvm_ad_rgb): 15 and 16 abort in instruction selection ("Cannot
      # select: fminimum"), 19 works; tools/mitsuba_env.py points DRJIT_LIBLLVM_PATH at it.
      libllvm19
      # tests/e2e/test_report.py renders report.html in a headless browser.
      chromium)

missing=()
for p in "${debs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing Debian packages: ${missing[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

venv="$root/.venv"
stamp="$venv/.delight-ok-2"
if [ ! -f "$stamp" ]; then
  echo "setup: creating Python venv in $venv (mitsuba, numpy; scikit-build-core lets pip fetch xatlas's source)"
  /usr/bin/python3 -m venv "$venv"
  "$venv/bin/pip" install -q --disable-pip-version-check "mitsuba==3.9.1" "numpy<3" "scikit-build-core"
  "$venv/bin/python" -c "import mitsuba, numpy" && touch "$stamp"
fi
