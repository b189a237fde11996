#!/usr/bin/env bash
# Re-makes the golden recording in fixtures/ from the current build. Run it only when a change
# to what the demo records is intended, and say so in the commit.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo run --quiet -- record --count 2 --until frames --out fixtures/demo-frames-2.mcap
ls -l fixtures/
