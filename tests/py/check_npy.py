"""Loads every item of an `.npy` dataset with numpy and compares it with the same item of an
MCAP dataset of the same spec, read with mcap + mcap-ros2-support. Prints one JSON object."""
import csv
import json
import sys
from pathlib import Path

import numpy as np
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def bag_arrays(path):
    accel, tacho = {}, []
    with open(path, "rb") as f:
        rd = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        for _schema, channel, _message, msg in rd.iter_decoded_messages():
            if channel.topic.endswith("/tacho"):
                tacho.extend(msg.pulse_sample_positions)
            elif hasattr(msg, "samples"):
                accel.setdefault(channel.topic, []).extend(msg.samples)
    return {t: np.asarray(v, dtype=np.float32) for t, v in accel.items()}, np.asarray(tacho)


def main():
    npy_dir, mcap_dir = Path(sys.argv[1]), Path(sys.argv[2])
    with open(mcap_dir / "manifest.csv", newline="") as f:
        mcap_rows = {r["id"]: r for r in csv.DictReader(f)}
    out = {"items": 0, "arrays": 0, "problems": []}
    with open(npy_dir / "manifest.csv", newline="") as f:
        for row in csv.DictReader(f):
            meta = json.loads((npy_dir / row["file"]).read_text())
            item = (npy_dir / row["file"]).parent
            accel, tacho = bag_arrays(mcap_dir / mcap_rows[row["id"]]["file"])
            n = int(row["sample_count"])
            for ch in meta["channels"]:
                a = np.load(item / ch["file"])
                if a.dtype != np.float32 or a.shape != (n,):
                    out["problems"].append(f"{ch['file']}: {a.dtype} {a.shape}, expected float32 ({n},)")
                elif not np.array_equal(a, accel[ch["topic"]]):
                    out["problems"].append(f"{ch['file']} differs from {ch['topic']} in the bag")
                out["arrays"] += 1
            t = np.load(item / meta["tacho"]["file"])
            if t.dtype != np.float64 or not np.array_equal(t, tacho):
                out["problems"].append(f"{row['id']}: tacho differs ({t.dtype}, {t.shape} vs {tacho.shape})")
            out["arrays"] += 1
            out["items"] += 1
    print(json.dumps(out))


if __name__ == "__main__":
    main()
