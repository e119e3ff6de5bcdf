"""Writes a bag as a rosbag2 folder split into two MCAP files (the first half of the messages
by time, then the rest), the layout `ros2 bag record --max-bag-duration` makes, with rosbags'
writer and one metadata.yaml listing both files in order."""
import shutil
import sys
from pathlib import Path

from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from ruamel.yaml import YAML

from type_hashes import sections


def rihs01(name, text):
    store = get_typestore(Stores.EMPTY)
    types = {}
    for n, body in sections(name, text):
        types.update(get_types_from_msg(body, n if "/msg/" in n else n.replace("/", "/msg/")))
    store.register(types)
    return store.hash_rihs01(name)


def main():
    src, dst = Path(sys.argv[1]), Path(sys.argv[2])
    tmp = dst.parent / (dst.name + ".parts")
    shutil.rmtree(tmp, ignore_errors=True)
    shutil.rmtree(dst, ignore_errors=True)
    tmp.mkdir(parents=True)
    with AnyReader([src], default_typestore=get_typestore(Stores.EMPTY)) as r:
        msgs = list(r.messages())
        cut = msgs[len(msgs) // 2][1]
        parts = [[m for m in msgs if m[1] < cut], [m for m in msgs if m[1] >= cut]]
        for k, part in enumerate(parts):
            with Writer(tmp / f"p{k}", version=9, storage_plugin=StoragePlugin.MCAP) as w:
                conns = {}
                for c in r.connections:
                    conns[c.id] = w.add_connection(
                        c.topic,
                        c.msgtype,
                        msgdef=c.msgdef.data,
                        rihs01=c.digest or rihs01(c.msgtype, c.msgdef.data),
                        offered_qos_profiles=c.ext.offered_qos_profiles,
                    )
                for conn, t, raw in part:
                    w.write(conns[conn.id], t, raw)
    dst.mkdir()
    yaml = YAML()
    metas = [yaml.load((tmp / f"p{k}" / "metadata.yaml").read_text()) for k in range(2)]
    info = metas[0]["rosbag2_bagfile_information"]
    names = []
    for k in range(2):
        name = f"{dst.name}_{k}.mcap"
        shutil.move(str(tmp / f"p{k}" / f"p{k}.mcap"), str(dst / name))
        names.append(name)
    info["relative_file_paths"] = names
    info["files"] = [
        dict(m["rosbag2_bagfile_information"]["files"][0], path=n) for m, n in zip(metas, names)
    ]
    with open(dst / "metadata.yaml", "w") as f:
        yaml.dump(metas[0], f)
    shutil.rmtree(tmp)
    print(len(parts[0]), len(parts[1]))


if __name__ == "__main__":
    main()
