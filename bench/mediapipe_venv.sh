#!/usr/bin/env bash
# Create a virtual environment with MediaPipe Hands for bench/hands.py, apart from the main venv:
# mediapipe 0.10.14 pins protobuf < 5 and declares jax, sounddevice and opencv-contrib-python, none of which
# the legacy hand solution needs, so it is installed without its declared dependencies and with the few
# it imports, pinned to releases that work together (numpy < 2 for its compiled extensions).
#
# Usage: bench/mediapipe_venv.sh [VENV_DIR]   (default: .venv-mediapipe at the repository root)
# Needs only a PyPI index (the wheels ship the palm-detection and hand-landmark models).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
venv="${1:-$root/.venv-mediapipe}"
python="${PYTHON:-python3.11}"
"$python" -m venv "$venv"
"$venv/bin/pip" install -q --no-deps "mediapipe==0.10.14"
# pip then warns that jax, jaxlib, opencv-contrib-python and sounddevice are missing: expected, unused here.
"$venv/bin/pip" install -q "numpy>=1.24,<2" "protobuf>=4.25.3,<5" "absl-py" "attrs>=19.1.0" \
  "flatbuffers>=2.0" "opencv-python-headless>=4.8,<4.11" "matplotlib<3.10" "pillow"
"$venv/bin/python" -c "import mediapipe as mp; mp.solutions.hands.Hands(static_image_mode=True).close(); print('mediapipe', mp.__version__, 'ok')"
