#!/usr/bin/env bash
# Installs everything gpdmp needs on a fresh Debian machine: apt packages (binutils:
# the tests read the shipped library's symbol versions with objdump), the project venv
# (.venv, pinned by packaging/requirements.txt: fmpy, libcosimpy, and ziglang with
# cargo-zigbuild, which link the FMU's library for glibc 2.17) and the Rust build.
# Idempotent: a second run only checks what is already there.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"

apt_pkgs=(binutils libclang-dev clang libegl1 libegl-mesa0 libgl1-mesa-dri libgles2 libopengl0 libgl1 fonts-dejavu-core libfontconfig1-dev pkg-config)
missing=()
for p in "${apt_pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: apt-get install ${missing[*]}"
  sudo_cmd=""; [ "$(id -u)" -ne 0 ] && sudo_cmd="sudo"
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq "${missing[@]}" >/dev/null
fi

if [ ! -x .venv/bin/python ]; then
  echo "setup: creating .venv"
  python3 -m venv .venv
fi
if ! cmp -s packaging/requirements.txt .venv/.requirements.installed; then
  echo "setup: pip install -r packaging/requirements.txt"
  .venv/bin/python -m pip install -q --disable-pip-version-check -r packaging/requirements.txt
  cp packaging/requirements.txt .venv/.requirements.installed
fi
# mujoco-rs links against the MuJoCo C library shipped in the pinned wheel.
mj_dir="$(.venv/bin/python -c 'import mujoco, os; print(os.path.dirname(mujoco.__file__))')"
ln -sf "$mj_dir/libmujoco.so.3.17.0" "$mj_dir/libmujoco.so"
ln -sfn "$mj_dir" .venv/mujoco
echo "setup: done (MuJoCo library in $mj_dir)"
