"""An independent ROS 2 peer: Eclipse Cyclone DDS subscribing to /rosout (rcl_interfaces/msg/Log,
the type written here from its definition).

Usage: cyclone_rosout.py SECONDS  -> prints one JSON list of [level, name, msg]."""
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
from ros_types import Time_


@dataclass
class Log_(IdlStruct, typename="rcl_interfaces::msg::dds_::Log_"):
    stamp: Time_
    level: t.uint8
    name: str
    msg: str
    file: str
    function: str
    line: t.uint32


def main():
    seconds = float(sys.argv[1])
    dp = DomainParticipant(0)
    qos = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(1000), Policy.Durability.Volatile)
    rd = DataReader(dp, Topic(dp, "rt/rosout", Log_), qos=qos)
    got = []
    end = time.time() + seconds
    while time.time() < end:
        for s in rd.take(N=100):
            if isinstance(s, Log_):
                got.append([s.level, s.name, s.msg])
        time.sleep(0.01)
    print(json.dumps(got))


if __name__ == "__main__":
    main()
