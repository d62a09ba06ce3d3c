#!/usr/bin/env bash
# Fresh clones of two commits of this repository, timed one after the other on this machine,
# installs included: `bash .ci/run` of OLD, of NEW, then `make main` of OLD, of NEW (each main
# after its clone's CI run, so its installs are done). Each clone installs through its own empty
# uv cache (UV_CACHE_DIR), so neither finds the other's downloads. Logs and clones in DIR.
#
#     bash benches/fresh_clones.sh OLD NEW [DIR]      (DIR default: /tmp/fresh_clones)
#
# Run it on an otherwise idle machine: it takes about an hour here and needs ~20 GB of disk.
set -u
old=$1 new=$2 dir=${3:-/tmp/fresh_clones}
repo=$(git -C "$(dirname "$0")/.." rev-parse --show-toplevel)
mkdir -p "$dir" && cd "$dir" && dir=$PWD
for pair in "old $old" "new $new"; do
  set -- $pair
  rm -rf "$1" "$1.uv-cache" && git clone -q "$repo" "$1" && git -C "$1" checkout -q "$2"
done
timed() { # name what command...
  local name=$1 what=$2; shift 2
  local start=$(date +%s)
  (cd "$name" && UV_CACHE_DIR="$dir/$name.uv-cache" "$@") > "$name.$what.log" 2>&1
  local rc=$? took=$(( $(date +%s) - start ))
  echo "$name ($(git -C "$name" rev-parse --short HEAD)) $what: rc=$rc $took s"
}
timed old ci bash .ci/run
timed new ci bash .ci/run
timed old main make main
timed new main make main
