#!/usr/bin/env bash
# Re-makes the golden recordings in fixtures/ from the current build. Run it only when a change
# to what vsph records is intended, and say so in the commit.
set -euo pipefail
cd "$(dirname "$0")/.."
tmp=$(mktemp -d)
cargo run --quiet -- record --count 2 --until frames --out fixtures/demo-frames-2.mcap
cargo run --quiet -- synth --out "$tmp/clip" --size 48x40 --frames 4 --noise 1
cargo run --quiet -- record --input "$tmp/clip" --scene "$tmp/clip/scene.toml" --until correct --out fixtures/recon-48x40.mcap
rm -rf "$tmp" fixtures/*-frames
ls -l fixtures/
