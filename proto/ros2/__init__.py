"""ROS 2's wire over Zenoh, as rmw_zenoh (the Tier-1 Zenoh RMW of ROS 2 Jazzy) lays it out.

Both the aisd bridge (``ais.server.ros2_bridge``) and the ``ros2`` driver speak it, so the
format lives here, once:

- ``names``: key expressions of topics, liveliness tokens of nodes, publishers and
  subscriptions, the compact QoS string, and the GID rmw_zenoh derives from a token;
- ``attachment``: the 33-byte attachment every rmw_zenoh put carries (sequence number,
  source timestamp, publisher GID);
- ``messages``: CDR payloads (with their encapsulation header) and RIHS01 type hashes,
  from ``rosbags``' ROS 2 Jazzy typestore, and builders for the messages aisd publishes;
- ``graph``: a ROS 2 node on a Zenoh session: its tokens, publishers and subscriptions.

Primary sources (ros2/rmw_zenoh): docs/design.md at 2feea92b2e423b74ae2a4c0171c56ac851db45af
(key expressions, token layout, attachment layout, examples), rmw_zenoh_cpp/src/detail/
liveliness_utils.cpp at 3411fdec149fe0c932f24d4d79ef908eb81d7482 (token construction, QoS
string, GID), attachment_helpers.cpp at 534747dca92adf15e1b1b975123037ca278db5ba and qos.cpp
at 1322545421bb9f937c9e91bb0d1edceb2d52186f (the default QoS). docs/ros2.md says which
distribution and release this follows.
"""

from ais.proto.ros2.attachment import ATTACHMENT_BYTES, Attachment, AttachmentError
from ais.proto.ros2.names import (
    DEFAULT_QOS,
    SENSOR_QOS,
    Qos,
    dds_type_name,
    entity_token,
    gid_of,
    mangle,
    node_token,
    qos_keyexpr,
    topic_key,
)

__all__ = [
    "ATTACHMENT_BYTES", "Attachment", "AttachmentError", "DEFAULT_QOS", "SENSOR_QOS", "Qos", "dds_type_name",
    "entity_token", "gid_of", "mangle", "node_token", "qos_keyexpr", "topic_key",
]
