#!/usr/bin/env bash
# Provision the MuJoCo C library that mujoco-rs links against, offline from PyPI.
#
# The PyPI wheel `mujoco==$MUJOCO_VERSION` carries libmujoco.so.$MUJOCO_VERSION and the headers.
# They are unpacked into .mujoco/ (git-ignored) at the repository root:
#   .mujoco/lib/libmujoco.so.$MUJOCO_VERSION, .mujoco/lib/libmujoco.so -> it, .mujoco/include/mujoco/*.h
# .cargo/config.toml points MUJOCO_DYNAMIC_LINK_DIR there and build.rs adds an rpath, so cargo
# build/run/test and the binaries find it with no environment set by hand.
#
# Idempotent: does nothing when the library is already there with the pinned hash.
# Needs python3 with pip (any version: the wheel's platform is named explicitly).
set -euo pipefail

MUJOCO_VERSION=3.17.0
# The one wheel we take; any cp3xx manylinux x86_64 wheel holds the same library.
WHEEL=mujoco-3.17.0-cp311-cp311-manylinux_2_27_x86_64.manylinux_2_28_x86_64.whl
WHEEL_SHA256=d66928d86a2d1b601bbaa4dc11db50214d17d5301bb8afd84721313b67ff0874

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
dest="$root/.mujoco"
lib="$dest/lib/libmujoco.so.$MUJOCO_VERSION"
stamp="$dest/wheel.sha256"

if [[ "$(uname -s)-$(uname -m)" != "Linux-x86_64" ]]; then
    echo "setup-mujoco: only Linux x86_64 is provisioned by this script (this is $(uname -s)-$(uname -m))." >&2
    echo "setup-mujoco: set MUJOCO_DYNAMIC_LINK_DIR to a MuJoCo $MUJOCO_VERSION lib/ folder instead." >&2
    exit 1
fi

if [[ -f "$lib" && -L "$dest/lib/libmujoco.so" && -f "$dest/include/mujoco/mujoco.h" \
      && "$(cat "$stamp" 2>/dev/null)" == "$WHEEL_SHA256" ]]; then
    echo "setup-mujoco: MuJoCo $MUJOCO_VERSION already provisioned in $dest"
    exit 0
fi

cache="${XDG_CACHE_HOME:-$HOME/.cache}/ngdf/wheels"
mkdir -p "$cache"
if [[ ! -f "$cache/$WHEEL" ]] || ! echo "$WHEEL_SHA256  $cache/$WHEEL" | sha256sum -c --quiet - 2>/dev/null; then
    echo "setup-mujoco: downloading mujoco==$MUJOCO_VERSION from PyPI"
    rm -f "$cache/$WHEEL"
    python3 -m pip download --quiet --no-deps --only-binary=:all: \
        --python-version 3.11 --implementation cp \
        --platform manylinux_2_28_x86_64 --platform manylinux_2_27_x86_64 \
        -d "$cache" "mujoco==$MUJOCO_VERSION"
fi
if ! echo "$WHEEL_SHA256  $cache/$WHEEL" | sha256sum -c --quiet -; then
    echo "setup-mujoco: $cache/$WHEEL does not have the pinned sha256 $WHEEL_SHA256" >&2
    exit 1
fi

tmp="$(mktemp -d "$root/.mujoco.tmp.XXXXXX")"
trap 'rm -rf "$tmp"' EXIT
python3 - "$cache/$WHEEL" "$tmp" "$MUJOCO_VERSION" <<'PY'
import sys, zipfile, os, shutil
wheel, out, version = sys.argv[1:]
os.makedirs(os.path.join(out, "lib"))
with zipfile.ZipFile(wheel) as z:
    with z.open(f"mujoco/libmujoco.so.{version}") as src, \
         open(os.path.join(out, "lib", f"libmujoco.so.{version}"), "wb") as dst:
        shutil.copyfileobj(src, dst)
    for name in z.namelist():
        if name.startswith("mujoco/include/mujoco/") and name.endswith(".h") and name.count("/") == 3:
            rel = name[len("mujoco/"):]
            os.makedirs(os.path.dirname(os.path.join(out, rel)), exist_ok=True)
            with z.open(name) as src, open(os.path.join(out, rel), "wb") as dst:
                shutil.copyfileobj(src, dst)
PY
chmod 0755 "$tmp/lib/libmujoco.so.$MUJOCO_VERSION"
ln -s "libmujoco.so.$MUJOCO_VERSION" "$tmp/lib/libmujoco.so"
echo "$WHEEL_SHA256" > "$tmp/wheel.sha256"
# Swap in atomically enough: a half-written .mujoco never stands under the final name.
rm -rf "$dest"
mv "$tmp" "$dest"
trap - EXIT
echo "setup-mujoco: MuJoCo $MUJOCO_VERSION provisioned in $dest"
