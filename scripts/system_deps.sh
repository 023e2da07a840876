#!/usr/bin/env bash
# Make sure the Debian packages the workbench needs are installed.
# As root: installs what is missing (apt-get update first). Otherwise: prints the exact apt line
# and fails. Quick (one dpkg-query) when everything is there.
set -euo pipefail
PKGS=(
  # Qt offscreen / xcb basics
  libgl1 libegl1 libxkbcommon0 libglib2.0-0 libfontconfig1 libfreetype6 libdbus-1-3 fonts-dejavu-core
  # QtMultimedia (audio preview)
  libva2 libva-drm2 libpulse0 libxrandr2 libxext6
  # speech: Festival with the kal diphone voice and the CMU lexicon
  festival festvox-kallpc16k festlex-cmu
)
missing=()
for p in "${PKGS[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
[ ${#missing[@]} -eq 0 ] && exit 0
if [ "$(id -u)" -eq 0 ]; then
  echo "installing Debian packages: ${missing[*]}" >&2
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}" >&2
else
  echo "The workbench needs these Debian packages. Run:" >&2
  echo "  sudo apt-get install -y ${missing[*]}" >&2
  exit 1
fi
