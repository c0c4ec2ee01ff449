"""Python client of the mfnav stack: ctypes mirrors of the wire messages and
iceoryx2 ports opened exactly as the Rust processes open them.

    from mfnav_client import open_node, Subscriber, WaitLoop, PoseEstimate
    node = open_node("my-tool")
    poses = Subscriber(node, "mfnav", PoseEstimate)
    loop = WaitLoop(); loop.input(poses)
    while (events := loop.wait()) is not None:
        for p in poses.drain():
            print(p.header.seq, p.pose.x, p.pose.y, p.pose.yaw)
"""

from .messages import *  # noqa: F401,F403
from .messages import ALL_TYPES, BY_TOPIC  # noqa: F401
from .ports import Publisher, Subscriber, WaitLoop, open_node  # noqa: F401
from .topics import ALL_TOPICS, DEFAULT_NAMESPACE, QOS, service_name  # noqa: F401
