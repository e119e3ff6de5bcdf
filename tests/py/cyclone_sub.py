"""An independent ROS 2 peer: Eclipse Cyclone DDS (PyPI cyclonedds) subscribing to rigsim's
accel topic, with the types written here from msgs/rigsim_msgs/msg/AccelBlock.msg.

Usage: cyclone_sub.py TOPIC SECONDS  -> prints one JSON object with what it received;
       cyclone_sub.py TOPIC,TOPIC,... SECONDS -> one such object per topic, by topic."""
import json
import sys
import time
from dataclasses import dataclass

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
import cyclonedds.idl.types as t
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration
from ros_types import Header_


@dataclass
class AccelBlock_(IdlStruct, typename="rigsim_msgs::msg::dds_::AccelBlock_"):
    header: Header_
    first_sample_index: t.uint64
    sample_rate_hz: t.float64
    unit: str
    samples: t.sequence[t.float32]


def report(got):
    idx = [g[0] for g in got]
    return {
        "count": len(got),
        "first_indices": idx[:3],
        "contiguous": all(b - a == g[1] for (a, b, g) in zip(idx, idx[1:], got)),
        "lengths": sorted(set(g[1] for g in got)),
        "rates": sorted(set(g[2] for g in got)),
        "units": sorted(set(g[3] for g in got)),
        "frames": sorted(set(g[4] for g in got)),
    }


def main():
    topics, seconds = sys.argv[1].split(","), float(sys.argv[2])
    dp = DomainParticipant(0)
    qos = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(100), Policy.Durability.Volatile)
    readers = {tp: DataReader(dp, Topic(dp, "rt" + tp, AccelBlock_), qos=qos) for tp in topics}
    got = {tp: [] for tp in topics}
    end = time.time() + seconds
    while time.time() < end:
        for tp, rd in readers.items():
            for s in rd.take(N=100):
                if isinstance(s, AccelBlock_):
                    got[tp].append((s.first_sample_index, len(s.samples), s.sample_rate_hz, s.unit, s.header.frame_id))
        time.sleep(0.01)
    if len(topics) == 1:
        print(json.dumps(report(got[topics[0]])))
    else:
        print(json.dumps({tp: report(g) for tp, g in got.items()}))


if __name__ == "__main__":
    main()
