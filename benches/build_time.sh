#!/usr/bin/env bash
# The release build of the extension crate from nothing, without and with the ONNX runtime
# (cargo feature `onnx`, tract), one after the other in fresh target folders (crates already
# downloaded), then the ratio. Run it on an otherwise idle machine: about 8 minutes here.
#
#     bash benches/build_time.sh [DIR]      (DIR default: /tmp/build_time)
set -eu
dir=${1:-/tmp/build_time}
cd "$(dirname "$0")/.."
cargo fetch -q
took() { # features
  rm -rf "$dir/$1" && local start=$(date +%s)
  CARGO_TARGET_DIR="$dir/$1" cargo build -q --release --lib --features "$1" >&2
  echo $(( $(date +%s) - start ))
}
without=$(took python)
with=$(took python,onnx)
echo "release build, features python: $without s; python,onnx: $with s; ratio $(python3 -c "print(f'{$with / $without:.1f}')")x"
