#!/usr/bin/env bash
# Installs the native ML libraries the workspace links or loads into the git-ignored `.deps/`,
# taken from pinned PyPI wheels so that no other host is needed:
#
#   .deps/libtorch/      the CPU half of libtorch 2.13.0, for `tch`/`torch-sys` (crate `train`)
#   .deps/onnxruntime/   libonnxruntime 1.31.1, loaded at run time by `ort` (crate `runtime`)
#
# and the OS package nats-server (the distributed trainer's message bus and its tests).
#
# `.cargo/config.toml` points LIBTORCH and ORT_DYLIB_PATH at these folders.
#
# Idempotent: a stamp holding the hash of this script is written last, so a rerun with the
# same pins is a quick no-op, and editing a pin (or anything here) redoes the install.
#
# Why only part of the torch wheel: the wheel is a CUDA build. libtorch_cuda.so alone is
# ~470 MB and wants cuDNN, cuBLAS, NCCL, ...; we take libtorch_cpu.so and its direct
# dependencies, and replace the wheel's libtorch.so (which only exists to pull in
# libtorch_cuda.so) with an empty stub, because torch-sys links `-ltorch`. libtorch_cpu.so
# itself needs libcudart.so.13 and libcupti.so.13 (the profiler links them), both small.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
DEPS="$ROOT/.deps"
WHEELS="$DEPS/wheels"
STAMP="$DEPS/.setup-stamp"

TORCH_VERSION=2.13.0
ORT_VERSION=1.31.1

# name==version, file name, sha256 (as listed on PyPI).
WHEEL_PINS=(
  "torch==$TORCH_VERSION torch-$TORCH_VERSION-cp311-cp311-manylinux_2_28_x86_64.whl 60fcdcb2f3876e21146cb4524ef06397d727ca9ad5f020818547e25075fe3cb7"
  "nvidia-cuda-runtime==13.0.96 nvidia_cuda_runtime-13.0.96-py3-none-manylinux2014_x86_64.manylinux_2_17_x86_64.whl 7f82250d7782aa23b6cfe765ecc7db554bd3c2870c43f3d1821f1d18aebf0548"
  "nvidia-cuda-cupti==13.0.85 nvidia_cuda_cupti-13.0.85-py3-none-manylinux_2_25_x86_64.whl 4eb01c08e859bf924d222250d2e8f8b8ff6d3db4721288cf35d14252a4d933c8"
  "onnxruntime==$ORT_VERSION onnxruntime-$ORT_VERSION-cp311-cp311-manylinux_2_28_x86_64.whl 5752bd508126ae7c49894d3b9d2e83f0c3d487319246d04c444b393308d7ad7f"
)

LIBTORCH="$DEPS/libtorch"
ORT_LIB="$DEPS/onnxruntime/lib/libonnxruntime.so.$ORT_VERSION"

log() { printf 'setup: %s\n' "$*"; }
die() { printf 'setup: error: %s\n' "$*" >&2; exit 1; }

stamp_key() { sha256sum "${BASH_SOURCE[0]}" | cut -d' ' -f1; }

already_done() {
  [[ -f "$STAMP" && "$(cat "$STAMP")" == "$(stamp_key)" ]] || return 1
  local f
  for f in "$LIBTORCH/lib/libtorch_cpu.so" "$LIBTORCH/lib/libtorch.so" \
           "$LIBTORCH/include/torch/csrc/api/include/torch/torch.h" \
           "$LIBTORCH/build-version" "$ORT_LIB"; do
    [[ -e "$f" ]] || return 1
  done
}

# --- nats-server, for the distributed trainer and its tests (docs/DISTRIBUTED.md): the OS
# package where there is one (Debian ships nats-server 2.9, JetStream included). Checked on
# every run, before the quick exit below, so a machine that lost it gets it back.
ensure_nats() {
  # Debian puts it in /usr/sbin, which not every user has on PATH (the tests look there too).
  command -v nats-server >/dev/null 2>&1 && return 0
  [[ -x /usr/sbin/nats-server ]] && return 0
  if ! command -v apt-get >/dev/null 2>&1; then
    die "nats-server is not installed and there is no apt-get here: install nats-server >= 2.9 (JetStream) from your OS packages and put it on PATH"
  fi
  local sudo=()
  [[ $(id -u) -eq 0 ]] || sudo=(sudo)
  log "installing the Debian package nats-server"
  "${sudo[@]}" apt-get update -q
  DEBIAN_FRONTEND=noninteractive "${sudo[@]}" apt-get install -y -q --no-install-recommends nats-server \
    || die "apt-get could not install nats-server (needed by the distributed tests)"
  command -v nats-server >/dev/null 2>&1 || [[ -x /usr/sbin/nats-server ]] \
    || die "nats-server installed but found neither on PATH nor in /usr/sbin"
}
ensure_nats

if already_done; then
  log "already done (.deps/libtorch, .deps/onnxruntime); delete $STAMP to force a reinstall"
  exit 0
fi

# --- Debian packages: a C/C++ compiler (the stub below, torch-sys's C++ shim) and python3.
ensure_debs() {
  local missing=() cmd pkg pair
  for pair in cc:gcc c++:g++ python3:python3; do
    cmd="${pair%%:*}" pkg="${pair#*:}"
    command -v "$cmd" >/dev/null 2>&1 || missing+=("$pkg")
  done
  [[ ${#missing[@]} -eq 0 ]] && return 0
  local sudo=()
  [[ $(id -u) -eq 0 ]] || sudo=(sudo)
  log "installing Debian packages: ${missing[*]}"
  "${sudo[@]}" apt-get update -q
  DEBIAN_FRONTEND=noninteractive "${sudo[@]}" apt-get install -y -q --no-install-recommends "${missing[@]}"
}
ensure_debs

# --- Wheels: reuse what is in .deps/wheels, fetch the rest from PyPI, check every hash.
mkdir -p "$WHEELS"
for pin in "${WHEEL_PINS[@]}"; do
  read -r spec file sha <<<"$pin"
  if [[ ! -f "$WHEELS/$file" ]]; then
    if ! python3 -m pip --version >/dev/null 2>&1; then
      die "pip is needed to download $spec (apt-get install python3-pip)"
    fi
    log "downloading $spec from PyPI"
    # Pinned to the tags of the file we expect, whatever python runs pip.
    python3 -m pip download --quiet --no-deps --only-binary=:all: \
      --python-version 3.11 --implementation cp --abi cp311 \
      --platform manylinux_2_28_x86_64 --platform manylinux_2_25_x86_64 \
      --platform manylinux_2_17_x86_64 --platform manylinux2014_x86_64 \
      -d "$WHEELS" "$spec"
    [[ -f "$WHEELS/$file" ]] || die "pip download $spec did not produce $WHEELS/$file"
  fi
  echo "$sha  $WHEELS/$file" | sha256sum --check --quiet - \
    || die "sha256 mismatch for $WHEELS/$file (delete it and rerun)"
done
wheel() { local pin; for pin in "${WHEEL_PINS[@]}"; do
  read -r spec file _ <<<"$pin"; [[ "${spec%%==*}" == "$1" ]] && { echo "$WHEELS/$file"; return; }; done
  die "no wheel pinned for $1"; }

# extract WHEEL DEST MEMBER... : a MEMBER ending in `/` is a folder copied whole (its prefix
# stripped); any other MEMBER is a file copied into DEST under its base name.
extract() {
  python3 - "$@" <<'PY'
import os, shutil, sys, zipfile
wheel, dest, members = sys.argv[1], sys.argv[2], sys.argv[3:]
os.makedirs(dest, exist_ok=True)
with zipfile.ZipFile(wheel) as z:
    names = z.namelist()
    for m in members:
        if m.endswith("/"):
            picked = [(n, n[len(m):]) for n in names if n.startswith(m) and not n.endswith("/")]
        else:
            picked = [(m, os.path.basename(m))] if m in names else []
        if not picked:
            sys.exit(f"setup: error: {m} not found in {os.path.basename(wheel)}")
        for name, rel in picked:
            out = os.path.join(dest, rel)
            os.makedirs(os.path.dirname(out), exist_ok=True)
            with z.open(name) as src, open(out, "wb") as dst:
                shutil.copyfileobj(src, dst, 1 << 20)
            os.chmod(out, 0o755 if ".so" in rel else 0o644)
PY
}

# --- libtorch (CPU): built in a scratch folder and moved into place, so a failed run leaves
# no half-made install behind.
log "unpacking libtorch $TORCH_VERSION (CPU) into .deps/libtorch"
tmp="$DEPS/libtorch.tmp"
rm -rf "$tmp"
extract "$(wheel torch)" "$tmp/include" torch/include/
extract "$(wheel torch)" "$tmp/lib" \
  torch/lib/libtorch_cpu.so torch/lib/libc10.so torch/lib/libgomp.so.1
extract "$(wheel nvidia-cuda-runtime)" "$tmp/lib" nvidia/cu13/lib/libcudart.so.13
extract "$(wheel nvidia-cuda-cupti)" "$tmp/lib" nvidia/cu13/lib/libcupti.so.13
cc -shared -fPIC -Wl,-soname,libtorch.so -o "$tmp/lib/libtorch.so" -x c /dev/null
# torch-sys links `-lgomp`; without this name the linker would need the system's libgomp dev
# files. Both carry the soname libgomp.so.1, so only the one next to libtorch_cpu is loaded.
ln -s libgomp.so.1 "$tmp/lib/libgomp.so"
# torch-sys compares this with its own pin (it drops any `+cu130` local part).
echo "$TORCH_VERSION" >"$tmp/build-version"
rm -rf "$LIBTORCH"
mv "$tmp" "$LIBTORCH"

log "unpacking onnxruntime $ORT_VERSION into .deps/onnxruntime"
tmp="$DEPS/onnxruntime.tmp"
rm -rf "$tmp"
extract "$(wheel onnxruntime)" "$tmp/lib" "onnxruntime/capi/libonnxruntime.so.$ORT_VERSION"
ln -s "libonnxruntime.so.$ORT_VERSION" "$tmp/lib/libonnxruntime.so.1"  # its soname
ln -s "libonnxruntime.so.$ORT_VERSION" "$tmp/lib/libonnxruntime.so"
rm -rf "$DEPS/onnxruntime"
mv "$tmp" "$DEPS/onnxruntime"

# --- Check that both load, and that onnxruntime reports the version we pinned.
log "checking that the libraries load"
python3 - "$LIBTORCH/lib" "$ORT_LIB" "$ORT_VERSION" <<'PY' || die "a library failed to load (see above)"
import ctypes, os, sys
torch_lib, ort_lib, ort_version = sys.argv[1:]
for name in ["libc10.so", "libtorch_cpu.so", "libtorch.so"]:
    path = os.path.join(torch_lib, name)
    try:
        ctypes.CDLL(path, mode=ctypes.RTLD_GLOBAL)
    except OSError as e:
        sys.exit(f"setup: error: cannot load {path}: {e}")
try:
    ort = ctypes.CDLL(ort_lib)
except OSError as e:
    sys.exit(f"setup: error: cannot load {ort_lib}: {e}")
# OrtApiBase is { GetApi, GetVersionString }, two function pointers.
ort.OrtGetApiBase.restype = ctypes.POINTER(ctypes.c_void_p)
base = ort.OrtGetApiBase()
version = ctypes.CFUNCTYPE(ctypes.c_char_p)(base[1])().decode()
if version != ort_version:
    sys.exit(f"setup: error: {ort_lib} reports version {version}, expected {ort_version}")
print(f"setup: libtorch_cpu and onnxruntime {version} load")
PY

stamp_key >"$STAMP"
log "done: LIBTORCH=.deps/libtorch ORT_DYLIB_PATH=${ORT_LIB#"$ROOT/"}"
