#!/usr/bin/env bash
# The extension's release build from nothing (the features pyproject.toml gives maturin), at two
# commits one after the other in fresh target folders (crates already downloaded), then the
# ratio. Run it on an otherwise idle machine.
#
#     bash benches/build_time.sh OLD NEW [DIR]      (DIR default: /tmp/build_time)
set -eu
old=$1 new=$2 dir=${3:-/tmp/build_time}
cd "$(dirname "$0")/.."
took() { # commit
  local src="$dir/$1"
  rm -rf "$src" && mkdir -p "$src" && git archive "$1" | tar -x -C "$src"
  local features
  features=$(python3 -c "import tomllib; print(','.join(tomllib.load(open('$src/pyproject.toml', 'rb'))['tool']['maturin']['features']))")
  (cd "$src" && cargo fetch -q)
  local start=$(date +%s)
  (cd "$src" && cargo build -q --release --lib --features "$features" >&2)
  echo "$(( $(date +%s) - start ))"
}
a=$(took "$old")
b=$(took "$new")
echo "release build from nothing: $old $a s, $new $b s; ratio $(python3 -c "print(f'{$b / $a:.2f}')")"
