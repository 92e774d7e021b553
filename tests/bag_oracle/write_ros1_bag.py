#!/usr/bin/python3
"""Writes a ROS 1 bag (format 2.0) from the JSON spec write_bag.js reads, with ROS 1's own
libraries: rosbag (the container, its chunks, bz2 and lz4 through roslz4, the index) and
the genpy message classes of sensor_msgs, nav_msgs, tf2_msgs and geometry_msgs (their
serialisation, md5sums and message definitions). The bag tests read what this writes.

    /usr/bin/python3 write_ros1_bag.py SPEC.json

SPEC: the fields write_bag.js reads ("out" ending in .bag, "messages" with ROS 2 field
names, which are mapped to ROS 1's: stamp.sec/nanosec -> secs/nsecs, CameraInfo's d k r p
-> D K R P), and
  "compression": "none" | "bz2" | "lz4", "chunk_size": rosbag's chunk_threshold in bytes,
  "tf_type": "tf2_msgs/TFMessage" (default) or "tf/tfMessage" (the older package's name,
             the same layout and md5sum: written by renaming the connection's type),
  "no_definition_topic": a topic whose connection header carries an empty
            message_definition (a bad bag: its type cannot be checked against its layout),
  "cut_at": a fraction of the file (0-1): the bag is closed (indexed) and then cut there,
            as a recorder killed mid-write leaves it; "unindexed": true leaves the bag as
            rosbag does before close(): chunks written, index_pos 0 (the .active file).
"""
import json
import os
import sys

import genpy
import rosbag
import rospy
from geometry_msgs.msg import TransformStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import CameraInfo, CompressedImage, Image
from tf2_msgs.msg import TFMessage

CLASSES = {
    "sensor_msgs/Image": Image,
    "sensor_msgs/CompressedImage": CompressedImage,
    "sensor_msgs/CameraInfo": CameraInfo,
    "nav_msgs/Odometry": Odometry,
    "tf2_msgs/TFMessage": TFMessage,
}
ROS1_FIELD = {"d": "D", "k": "K", "r": "R", "p": "P"}


class OldTfMessage(TFMessage):
    """tf/tfMessage, the name ROS 1 bags before tf2 carry: TFMessage's layout and md5sum."""

    __slots__ = []
    _type = "tf/tfMessage"


def without_definition(cls):
    """The class with an empty message definition, for a bad connection header."""
    return type(cls.__name__, (cls,), {"__slots__": [], "_full_text": ""})


def fill(msg, values):
    """Sets a genpy message's fields from a dict of ROS 2 names."""
    for key, value in values.items():
        name = ROS1_FIELD.get(key, key) if isinstance(msg, CameraInfo) else key
        current = getattr(msg, name)
        if isinstance(current, genpy.Time):
            setattr(msg, name, rospy.Time(int(value["sec"]), int(value["nanosec"])))
        elif isinstance(current, genpy.Message):
            fill(current, value)
        elif name == "transforms":
            items = []
            for v in value:
                t = TransformStamped()
                fill(t, v)
                items.append(t)
            setattr(msg, name, items)
        elif isinstance(value, dict):
            fill(current, value)
        else:
            setattr(msg, name, value)


def main():
    spec = json.load(open(sys.argv[1]))
    out = spec["out"]
    compression = spec.get("compression", "none") or "none"
    bag = rosbag.Bag(out, "w", compression=compression, chunk_threshold=int(spec.get("chunk_size", 768 * 1024)))
    old_tf = spec.get("tf_type", "tf2_msgs/TFMessage") == "tf/tfMessage"
    for m in spec["messages"]:
        ros1_type = m["type"].replace("/msg/", "/")
        cls = OldTfMessage if old_tf and ros1_type == "tf2_msgs/TFMessage" else CLASSES[ros1_type]
        if m["topic"] == spec.get("no_definition_topic"):
            cls = without_definition(cls)
        msg = cls()
        values = dict(m["msg"])
        data_file = m.get("data_file")
        fill(msg, values)
        if data_file:
            msg.data = open(data_file, "rb").read()
        ns = int(m["log_time"])
        bag.write(m["topic"], msg, t=rospy.Time(ns // 1000000000, ns % 1000000000))
    if spec.get("unindexed"):
        # What a recorder killed before close() leaves: the open chunk written out, the
        # header's index_pos still 0, no index section.
        if bag._chunk_open:
            bag._stop_writing_chunk()
        bag._file.flush()
        bag._file.close()
        return
    bag.close()
    cut = spec.get("cut_at")
    if cut is not None:
        size = os.path.getsize(out)
        with open(out, "r+b") as f:
            f.truncate(int(size * float(cut)))


if __name__ == "__main__":
    main()
