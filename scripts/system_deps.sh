#!/usr/bin/env bash
# Make sure the Debian packages the workbench needs are installed.
# As root: installs what is missing (apt-get update first). Otherwise: prints the exact apt line
# and fails. Quick (one dpkg-query) when everything is there.
# --test also wants what the tests need: PulseAudio (a private server with a null sink, started
# by tests/test_audio_output.py) and its tools; missing as non-root, that test is skipped.
set -euo pipefail
TEST_PKGS=()
if [ "${1:-}" = "--test" ]; then
  # not where PipeWire serves PulseAudio clients (the packages conflict); the test then skips
  if ! dpkg-query -W -f='${Status}' pipewire-pulse 2>/dev/null | grep -q "install ok installed"; then
    TEST_PKGS=(pulseaudio pulseaudio-utils)
  fi
fi
PKGS=(
  # Qt offscreen / xcb basics
  libgl1 libegl1 libxkbcommon0 libglib2.0-0 libfontconfig1 libfreetype6 libdbus-1-3 fonts-dejavu-core
  # Qt's xcb platform (a real window on an X11 desktop; Qt 6.5+ needs libxcb-cursor0)
  libxkbcommon-x11-0 libx11-xcb1 libxcb-cursor0 libxcb-icccm4 libxcb-image0 libxcb-keysyms1
  libxcb-randr0 libxcb-render-util0 libxcb-shape0 libxcb-xinerama0 libxcb-xkb1 libxcb-xfixes0
  # QtMultimedia (audio preview)
  libva2 libva-drm2 libpulse0 libxrandr2 libxext6
  # speech: Festival with the kal diphone voice and the CMU lexicon
  festival festvox-kallpc16k festlex-cmu
  # the 2.5D avatar's OpenGL renderer (moderngl, headless through EGL on Mesa's llvmpipe)
  libegl-mesa0 libgl1-mesa-dri
)
installed() { dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep -q "install ok installed"; }
missing=()
for p in "${PKGS[@]}"; do
  installed "$p" || missing+=("$p")
done
missing_test=()
for p in "${TEST_PKGS[@]+"${TEST_PKGS[@]}"}"; do
  installed "$p" || missing_test+=("$p")
done
if [ ${#missing_test[@]} -gt 0 ] && [ "$(id -u)" -ne 0 ]; then
  echo "The audio output test needs: sudo apt-get install -y ${missing_test[*]} (skipped without)" >&2
  missing_test=()
fi
missing+=("${missing_test[@]+"${missing_test[@]}"}")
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
