"""RIHS01 type hashes by rosbags: of each schema text in the JSON file argv[1] ({type:
ros2msg text}), registered in an empty type store, and of the same names in rosbags' own
ROS 2 Jazzy store where it has them. Prints {"from_text": {...}, "jazzy": {...}}."""
import json
import sys

from rosbags.typesys import Stores, get_types_from_msg, get_typestore


def sections(name, text):
    """The ros2msg concatenation: the type's definition, then `MSG: pkg/Type` parts."""
    parts, current, body = [], name, []
    for line in text.splitlines():
        if line.startswith("=" * 80):
            parts.append((current, "\n".join(body)))
            current, body = None, []
        elif current is None and line.startswith("MSG: "):
            current = line[5:].strip()
        else:
            body.append(line)
    parts.append((current, "\n".join(body)))
    return parts


def main():
    schemas = json.load(open(sys.argv[1]))
    out = {"from_text": {}, "jazzy": {}}
    jazzy = get_typestore(Stores.ROS2_JAZZY)
    for name, text in schemas.items():
        store = get_typestore(Stores.EMPTY)
        types = {}
        for n, body in sections(name, text):
            full = n if "/msg/" in n else n.replace("/", "/msg/")
            types.update(get_types_from_msg(body, full))
        store.register(types)
        out["from_text"][name] = store.hash_rihs01(name)
        if name in jazzy.fielddefs:
            out["jazzy"][name] = jazzy.hash_rihs01(name)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
