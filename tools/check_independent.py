#!/usr/bin/env python3
"""Reads a vsph recording with independent tools (not vsph's code).

  python3 tools/check_independent.py run.mcap [run.rrd]

Every message of run.mcap is decoded by the Python `mcap` reader: protobuf channels through
`mcap-protobuf-support`, from the FileDescriptorSet embedded in the file's schema records; JSON
channels by `json`. With run.rrd, `rerun rrd verify` (rerun-sdk 0.35) checks the Rerun file, and
`rerun rrd print` that it names the recording and carries the viewer's layout: a blueprint whose
views are the ones the mirror sends (src/log/mirror.rs).
Needs: pip install mcap mcap-protobuf-support rerun-sdk==0.35.0. Exits non-zero on any failure.
"""
import collections
import json
import subprocess
import sys

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory


def check_mcap(path):
    counts = collections.Counter()
    factory = DecoderFactory()
    decoders = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        for schema, channel, message in reader.iter_messages(log_time_order=True):
            if channel.message_encoding == "json":
                record = json.loads(message.data)
                assert isinstance(record, dict), channel.topic
            else:
                if channel.id not in decoders:
                    decoders[channel.id] = factory.decoder_for(channel.message_encoding, schema)
                decoded = decoders[channel.id](message.data)
                assert decoded is not None, channel.topic
            counts[(channel.topic, schema.name if schema else "")] += 1
    for (topic, schema), n in sorted(counts.items()):
        print(f"{topic:<24} {schema:<26} {n:>6} decoded")
    total = sum(counts.values())
    assert total == summary.statistics.message_count, (total, summary.statistics.message_count)
    print(f"{path}: all {total} messages decoded by the Python mcap reader")


def check_rrd(path):
    result = subprocess.run(["rerun", "rrd", "verify", path], capture_output=True, text=True)
    print(result.stdout.strip() or result.stderr.strip())
    if result.returncode != 0:
        sys.exit(f"rerun rrd verify failed on {path}")
    print(f"{path}: verified by `rerun rrd verify`")
    printed = subprocess.run(["rerun", "rrd", "print", "-vvv", path], capture_output=True, text=True)
    if printed.returncode != 0:
        sys.exit(f"rerun rrd print failed on {path}: {printed.stderr.strip()}")
    out = printed.stdout
    if "BlueprintActivationCommand" not in out or "make_active: true" not in out:
        sys.exit(f"{path}: no blueprint made active")
    views = ["video", "rendered", "water and solids", "height field", "recon", "sph", "correct", "mesh", "timing"]
    missing = [v for v in views if f"[{v}]" not in out]
    if missing:
        sys.exit(f"{path}: the blueprint lacks the views {missing}")
    if "RecordingInfo:name" not in out:
        sys.exit(f"{path}: the recording has no name")
    print(f"{path}: named, with a blueprint of {len(views)} views (`rerun rrd print`)")


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    check_mcap(sys.argv[1])
    if len(sys.argv) > 2:
        check_rrd(sys.argv[2])
