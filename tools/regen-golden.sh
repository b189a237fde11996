#!/usr/bin/env bash
# Re-makes the golden recordings in fixtures/ from the current build. Run it only when a change
# to what vsph records is intended, and say so in the commit.
#
# - demo-frames-2.mcap: the built-in demo's first two frames;
# - pipeline-48x40.mcap: every stage (frames to render) on a 4-frame 48x40 synthetic clip with
#   the box of fixtures/golden-solid.toml, recorded from inside the temporary folder so that
#   /run/info names the input as the test does (`clip`).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
cargo build --quiet
vsph="$root/target/debug/vsph"
[ -n "${CARGO_TARGET_DIR:-}" ] && vsph="$CARGO_TARGET_DIR/debug/vsph"
"$vsph" record --count 2 --until frames --out fixtures/demo-frames-2.mcap
tmp=$(mktemp -d)
(
  cd "$tmp"
  "$vsph" synth --out clip --size 48x40 --frames 4 --noise 1
  cat clip/scene.toml "$root/fixtures/golden-solid.toml" > scene.toml
  "$vsph" record --input clip --scene scene.toml --out "$root/fixtures/pipeline-48x40.mcap"
)
rm -rf "$tmp" fixtures/*-frames
ls -l fixtures/
