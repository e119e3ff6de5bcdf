"""Decodes a bag (an MCAP file or a rosbag2 folder of them) completely with two independent
readers, from its embedded schemas only: rosbags (empty typestore) and mcap +
mcap-ros2-support; lists each MCAP file's metadata records. Prints one JSON object."""
import json
import sys
from pathlib import Path

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from ruamel.yaml import YAML


def main():
    bag = Path(sys.argv[1])
    out = {"rosbags": {}, "mcap_ros2": {}}
    with AnyReader([bag], default_typestore=get_typestore(Stores.EMPTY)) as r:
        for conn, _t, raw in r.messages():
            m = r.deserialize(raw, conn.msgtype)
            d = out["rosbags"].setdefault(conn.topic, {"type": conn.msgtype, "count": 0, "samples": 0})
            d["count"] += 1
            if hasattr(m, "samples"):
                d["samples"] += len(m.samples)
    # a rosbag2 folder: its files in the order its metadata.yaml lists them
    if bag.is_dir():
        info = YAML(typ="safe").load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        files = [bag / Path(p).name for p in info["relative_file_paths"]]
    else:
        files = [bag]
    out["mcap_metadata"] = []
    for path in files:
        with open(path, "rb") as f:
            for m in make_reader(f).iter_metadata():
                meta = dict(m.metadata)
                # rosbag2's serialized BagMetadata, parsed (a YAML document)
                serialized = meta.pop("serialized_metadata", None)
                record = {"file": Path(path).name, "name": m.name, "metadata": meta}
                if serialized is not None:
                    record["serialized_metadata"] = YAML(typ="safe").load(serialized)
                out["mcap_metadata"].append(record)
        with open(path, "rb") as f:
            rd = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
            for schema, channel, _message, msg in rd.iter_decoded_messages():
                d = out["mcap_ros2"].setdefault(channel.topic, {"type": schema.name, "count": 0, "samples": 0})
                d["count"] += 1
                if hasattr(msg, "samples"):
                    d["samples"] += len(msg.samples)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
