"""ROS 2 message types the independent Cyclone DDS peers share, written from their .msg
definitions (DDS type names as rosidl maps them)."""
from dataclasses import dataclass

from cyclonedds.idl import IdlStruct
import cyclonedds.idl.types as t


@dataclass
class Time_(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: t.int32
    nanosec: t.uint32


@dataclass
class Header_(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time_
    frame_id: str
