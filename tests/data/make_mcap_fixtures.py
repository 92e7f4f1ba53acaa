"""Regenerate the MCAP fixtures of tests/data from MIT BVH files beside them.

    .venv/bin/python tests/data/make_mcap_fixtures.py

Both files hold one `foxglove.FrameTransforms` per frame on `/tf` (world -> root -> children,
End Sites included, metres, Z-up), built straight from the BVH's local channels (not through the
package's MCAP writer), with two other writers than retarget's own:
- mixamo_free_frametransforms.mcap: mixamo_free_lf.bvh, protobuf through
  `mcap_protobuf.writer.Writer` (zstd chunks).
- tiny_2joint_frametransforms_json.mcap: tiny_2joint_crlf.bvh, JSON through the plain
  `mcap.writer.Writer`, uncompressed chunks, with the official JSON schema.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from mcap.writer import CompressionType
from mcap.writer import Writer as RawWriter
from mcap_protobuf.writer import Writer as ProtobufWriter

from retarget.io.bvh import load_bvh
from retarget.io.foxglove import frame_transforms, message_to_json
from retarget.io.mcap_write import json_schema_bytes

HERE = Path(__file__).resolve().parent


def transforms_per_frame(bvh_path: Path):
    """(log time ns, FrameTransforms) per frame, from the clip's local translations/rotations."""
    clip = load_bvh(bvh_path)
    motion, skel = clip.motion, clip.skeleton
    offsets = motion.offsets_per_frame()
    parents = ["world"] + [skel.names[p] for p in skel.parents[1:]]
    for k in range(motion.num_frames):
        translations = offsets[k].copy()
        translations[0] = motion.root_translation[k]
        time_ns = round(k * clip.frame_time_s * 1e9)
        yield time_ns, frame_transforms(time_ns, parents, skel.names, translations, motion.local_rotations[k])


def main() -> None:
    with open(HERE / "mixamo_free_frametransforms.mcap", "wb") as handle:
        with ProtobufWriter(handle) as writer:
            for time_ns, message in transforms_per_frame(HERE / "mixamo_free_lf.bvh"):
                writer.write_message("/tf", message, log_time=time_ns, publish_time=time_ns)
    with open(HERE / "tiny_2joint_frametransforms_json.mcap", "wb") as handle:
        writer = RawWriter(handle, compression=CompressionType.NONE)
        writer.start(profile="", library="make_mcap_fixtures")
        schema = writer.register_schema(
            "foxglove.FrameTransforms", "jsonschema", json_schema_bytes("foxglove.FrameTransforms")
        )
        channel = writer.register_channel("/tf", "json", schema)
        for time_ns, message in transforms_per_frame(HERE / "tiny_2joint_crlf.bvh"):
            data = json.dumps(message_to_json(message)).encode()
            writer.add_message(channel, log_time=time_ns, publish_time=time_ns, data=data)
        writer.finish()


if __name__ == "__main__":
    np.seterr(all="raise")
    main()
