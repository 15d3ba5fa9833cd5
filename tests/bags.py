"""Writing small ROS bags for the reader tests, with rosbags' own writers."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_typestore

if TYPE_CHECKING:
    from pathlib import Path

ROS1 = get_typestore(Stores.ROS1_NOETIC)
ROS2 = get_typestore(Stores.ROS2_HUMBLE)


def imu_messages(store, n: int, rate: float, t0_ns: int = 1_600_000_000_000_000_000, gyro=None):
    """n Imu messages: gyro (k, 2k, 3k) * 1e-3 rad/s (or gyro[k]), accel (0, 0, 9.81 + k / 1e3)."""
    T = store.types
    Imu, Header, Time = (
        T["sensor_msgs/msg/Imu"],
        T["std_msgs/msg/Header"],
        T["builtin_interfaces/msg/Time"],
    )
    V3, Q = T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Quaternion"]
    cov = np.zeros(9)
    out = []
    for k in range(n):
        ns = t0_ns + round(k * 1e9 / rate)
        hdr = (
            Header(seq=k, stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), frame_id="imu")
            if store is ROS1
            else Header(stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), frame_id="imu")
        )
        m = Imu(
            header=hdr,
            orientation=Q(x=0.0, y=0.0, z=0.0, w=1.0),
            orientation_covariance=cov,
            angular_velocity=(
                V3(x=k * 1e-3, y=2 * k * 1e-3, z=3 * k * 1e-3)
                if gyro is None
                else V3(x=float(gyro[k, 0]), y=float(gyro[k, 1]), z=float(gyro[k, 2]))
            ),
            angular_velocity_covariance=cov,
            linear_acceleration=V3(x=0.0, y=0.0, z=9.81 + k * 1e-3),
            linear_acceleration_covariance=cov,
        )
        out.append((ns, m))
    return out


def write_ros1(
    path: Path, topics: dict[str, tuple[int, float]], extra: bool = True, gyro=None
) -> Path:
    """A ROS 1 bag with an Imu topic per entry {topic: (n, rate)} and a String topic."""
    with Writer1(path) as w:
        for topic, (n, rate) in topics.items():
            c = w.add_connection(topic, "sensor_msgs/msg/Imu", typestore=ROS1)
            for ns, m in imu_messages(ROS1, n, rate, gyro=gyro):
                w.write(c, ns, ROS1.serialize_ros1(m, "sensor_msgs/msg/Imu"))
        if extra:
            S = ROS1.types["std_msgs/msg/String"]
            c = w.add_connection("/chatter", "std_msgs/msg/String", typestore=ROS1)
            w.write(c, 1, ROS1.serialize_ros1(S(data="hi"), "std_msgs/msg/String"))
    return path


def write_ros2(path: Path, n: int, rate: float, storage: str = "sqlite3", gyro=None) -> Path:
    """A ROS 2 bag folder with one Imu topic /imu/data."""
    plugin = StoragePlugin.SQLITE3 if storage == "sqlite3" else StoragePlugin.MCAP
    with Writer2(path, version=9, storage_plugin=plugin) as w:
        c = w.add_connection("/imu/data", "sensor_msgs/msg/Imu", typestore=ROS2)
        for ns, m in imu_messages(ROS2, n, rate, gyro=gyro):
            w.write(c, ns, ROS2.serialize_cdr(m, "sensor_msgs/msg/Imu"))
    return path
