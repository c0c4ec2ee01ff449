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

import iceoryx2 as _iox2

# As the Rust processes do (plumbing's init): iceoryx2's own notices, such
# as "No config file was loaded", only at error level unless IOX2_LOG_LEVEL
# asks for more.
_iox2.set_log_level_from_env_or(_iox2.LogLevel.Error)

from .messages import *  # noqa: F401,F403,E402
from .messages import ALL_TYPES, BY_TOPIC  # noqa: F401,E402
from .ports import Publisher, Subscriber, WaitLoop, open_node  # noqa: F401,E402
from .topics import (  # noqa: F401,E402
    ALL_TOPICS, DEFAULT_NAMESPACE, OTHER_TOPIC_QOS, QOS, qos_of, service_name,
)

try:
    from importlib.metadata import PackageNotFoundError, version as _version

    __version__ = _version("mfnav-client")
except PackageNotFoundError:  # a checkout on sys.path, not installed
    __version__ = None
