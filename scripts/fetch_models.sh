#!/usr/bin/env bash
# Fetch the model files of mftool's default learned backends, at setup time (mftool never downloads at run
# time). Idempotent: a stamp records what was fetched, and a run with a matching stamp does nothing.
#
# MediaPipe Hands (the "mediapipe" hand backend): palm_detection_full.tflite and hand_landmark_full.tflite,
# taken from the mediapipe 0.10.14 wheel on the package index (Apache-2.0; the wheel itself is not installed).
#
# Usage: scripts/fetch_models.sh [DEST]   (default: $MFTOOL_MODELS, else .venv/share/mftool/models)
# Needs the venv's pip (scripts/bootstrap.sh runs this after installing the dependencies).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PY="${MFTOOL_PYTHON:-$ROOT/.venv/bin/python}"
DEST="${1:-${MFTOOL_MODELS:-$ROOT/.venv/share/mftool/models}}"

MP_VERSION="0.10.14"
# The wheel is platform-specific, its .tflite files are not: always take the same one.
MP_WHEEL_ARGS=(--platform manylinux_2_17_x86_64 --python-version 3.11 --implementation cp --only-binary=:all:)
declare -A SHA256=(
  [palm_detection_full.tflite]=1b14e9422c6ad006cde6581a46c8b90dd573c07ab7f3934b5589e7cea3f89a54
  [hand_landmark_full.tflite]=11c272b891e1a99ab034208e23937a8008388cf11ed2a9d776ed3d01d0ba00e3
)
declare -A MEMBER=(
  [palm_detection_full.tflite]=mediapipe/modules/palm_detection/palm_detection_full.tflite
  [hand_landmark_full.tflite]=mediapipe/modules/hand_landmark/hand_landmark_full.tflite
)

dir="$DEST/mediapipe"
stamp="$dir/.mftool-models"
want="mediapipe==$MP_VERSION ${SHA256[palm_detection_full.tflite]} ${SHA256[hand_landmark_full.tflite]}"
if [ "$(cat "$stamp" 2>/dev/null)" = "$want" ] \
  && [ -f "$dir/palm_detection_full.tflite" ] && [ -f "$dir/hand_landmark_full.tflite" ]; then
  exit 0
fi

echo "fetching MediaPipe Hands models (mediapipe==$MP_VERSION wheel, Apache-2.0) into $dir ..." >&2
mkdir -p "$dir"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
"$PY" -m pip download -q --no-deps "${MP_WHEEL_ARGS[@]}" "mediapipe==$MP_VERSION" -d "$tmp" >&2
wheel="$(ls "$tmp"/mediapipe-*.whl)"
for name in "${!MEMBER[@]}"; do
  "$PY" - "$wheel" "${MEMBER[$name]}" "$tmp/$name" <<'PYEOF'
import shutil, sys, zipfile
with zipfile.ZipFile(sys.argv[1]) as z, z.open(sys.argv[2]) as src, open(sys.argv[3], "wb") as dst:
    shutil.copyfileobj(src, dst)
PYEOF
  got="$(sha256sum "$tmp/$name" | cut -d' ' -f1)"
  if [ "$got" != "${SHA256[$name]}" ]; then
    echo "fetch_models.sh: $name from mediapipe==$MP_VERSION has sha256 $got, expected ${SHA256[$name]}" >&2
    exit 1
  fi
  mv "$tmp/$name" "$dir/$name"
done
cat > "$dir/SOURCE.txt" <<TXT
palm_detection_full.tflite and hand_landmark_full.tflite: MediaPipe Hands models by Google, Apache License 2.0,
extracted from the mediapipe==$MP_VERSION wheel (PyPI) by mftool's scripts/fetch_models.sh.
TXT
echo "$want" > "$stamp"
