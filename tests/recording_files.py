"""Writing recordings as files, for the loader and training tests: CSV and ROS 1 / ROS 2 bags."""

import numpy as np

from intent.recording import JOINT_CHANNELS


def write_csv(path, data, *, time_step=0.01, channels=JOINT_CHANNELS):
    time = np.arange(data.shape[0]) * time_step
    header = "time_s," + ",".join(channels)
    np.savetxt(path, np.column_stack((time, data)), delimiter=",", header=header, comments="", fmt="%.9f")


def write_bag(path, data, *, ros1, topic="/joint_states", joint_names=None):
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    joint_state = store.types["sensor_msgs/msg/JointState"]
    header_type = store.types["std_msgs/msg/Header"]
    time_type = store.types["builtin_interfaces/msg/Time"]
    names = joint_names or [*(f"joint_{i}" for i in range(1, 8)), "finger_joint"]
    if ros1:
        from rosbags.rosbag1 import Writer

        writer = Writer(path)
    else:
        from rosbags.rosbag2 import Writer

        writer = Writer(path, version=9)
    with writer:
        connection = writer.add_connection(topic, joint_state.__msgtype__, typestore=store)
        for index, row in enumerate(data):
            stamp_ns = 1_000_000_000 + index * 10_000_000
            header = (
                header_type(seq=index, stamp=time_type(sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9), frame_id="")
                if ros1
                else header_type(stamp=time_type(sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9), frame_id="")
            )
            message = joint_state(header=header, name=names, position=row[:8], velocity=row[8:16], effort=row[16:24])
            raw = (
                store.serialize_ros1(message, joint_state.__msgtype__)
                if ros1
                else store.serialize_cdr(message, joint_state.__msgtype__)
            )
            writer.write(connection, stamp_ns, raw)
