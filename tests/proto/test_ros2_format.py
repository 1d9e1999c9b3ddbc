"""ais.proto.ros2 against rmw_zenoh's own byte-exact examples.

Every expected string below is copied from ros2/rmw_zenoh docs/design.md at commit
2feea92b2e423b74ae2a4c0171c56ac851db45af ("Topic and Service name mapping to Zenoh key
expressions" and "Graph Cache", examples using demo_nodes_cpp); the attachment layout is that
file's "Publishers" section. The type hashes come from rosbags' Jazzy typestore, so the key
tests also check that rosbags hashes std_msgs/msg/String as ROS 2 does.
"""

from __future__ import annotations

import math
import struct

import pytest
import xxhash
from zenoh.ext import Int64, z_serialize

from ais.proto.ros2 import Attachment, AttachmentError, Qos, dds_type_name, entity_token, gid_of, node_token
from ais.proto.ros2 import messages as m
from ais.proto.ros2.names import SENSOR_QOS, check_topic, qos_keyexpr, topic_key

STRING_HASH = "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"  # design.md
STRING_DDS = "std_msgs::msg::dds_::String_"


def test_rosbags_hashes_std_msgs_string_as_rmw_zenoh_documents() -> None:
    assert m.wire_type(m.STRING) == (STRING_DDS, STRING_HASH)


def test_topic_keys_match_the_design_doc_examples() -> None:
    dds, h = m.wire_type(m.STRING)
    assert topic_key(0, "/chatter", dds, h) == (
        "0/chatter/std_msgs::msg::dds_::String_/RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18")
    assert topic_key(0, "/robot1/chatter", dds, h) == (
        "0/robot1/chatter/std_msgs::msg::dds_::String_/"
        "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18")


def test_liveliness_tokens_match_the_design_doc_examples() -> None:
    assert node_token(2, "aac3178e146ba6f1fc6e6a4085e77f21", 0, "listener") == (
        "@ros2_lv/2/aac3178e146ba6f1fc6e6a4085e77f21/0/0/NN/%/%/listener")
    assert entity_token(2, "aac3178e146ba6f1fc6e6a4085e77f21", 0, 10, "MS", "listener", "/chatter", STRING_DDS,
                        STRING_HASH, Qos(depth=10)) == (
        "@ros2_lv/2/aac3178e146ba6f1fc6e6a4085e77f21/0/10/MS/%/%/listener/%chatter/std_msgs::msg::dds_::String_/"
        "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18/::,10:,:,:,,")
    assert entity_token(2, "8b20917502ee955ac4476e0266340d5c", 0, 10, "MP", "talker", "/chatter", STRING_DDS,
                        STRING_HASH, Qos(depth=7)) == (
        "@ros2_lv/2/8b20917502ee955ac4476e0266340d5c/0/10/MP/%/%/talker/%chatter/std_msgs::msg::dds_::String_/"
        "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18/::,7:,:,:,,")


def test_qos_fields_left_empty_only_when_they_are_rmw_zenohs_defaults() -> None:
    # qos.cpp defaults: reliable, volatile, keep last, depth 42 -> every field empty.
    assert qos_keyexpr(Qos(depth=42)) == "::,:,:,:,,"
    assert qos_keyexpr(SENSOR_QOS) == "2::,5:,:,:,,"  # best effort (2), depth 5


def test_gid_is_xxh3_128_low_then_high_little_endian() -> None:
    token = "@ros2_lv/2/aac3178e146ba6f1fc6e6a4085e77f21/0/0/NN/%/%/listener"
    d = xxhash.xxh3_128(token.encode()).digest()  # canonical form: big-endian high64, low64
    assert gid_of(token) == d[8:][::-1] + d[:8][::-1]


def test_the_attachment_is_the_documented_33_bytes_and_what_zenohs_serializer_writes() -> None:
    gid = bytes(range(16))
    att = Attachment(5, 1_700_000_000_123_456_789, gid)
    raw = att.encode()
    # design.md: 8 bytes int64 LE sequence number, 8 bytes int64 LE ns timestamp, 1 byte GID length, 16 bytes.
    assert raw == struct.pack("<q", 5) + struct.pack("<q", 1_700_000_000_123_456_789) + b"\x10" + gid
    # rmw_zenoh writes it with zenoh's ext serializer (attachment_helpers.cpp): the same bytes.
    assert raw == z_serialize((Int64(5), Int64(1_700_000_000_123_456_789), gid)).to_bytes()
    assert Attachment.decode(raw) == att


@pytest.mark.parametrize("raw, why", [
    (None, "no attachment"), (b"", "0 bytes"), (b"\x00" * 32, "32 bytes"),
    (struct.pack("<qqB", 1, 2, 15) + b"\x00" * 16, "GID length 15"),
])
def test_a_bad_attachment_says_what_is_wrong(raw: bytes | None, why: str) -> None:
    with pytest.raises(AttachmentError, match=why):
        Attachment.decode(raw)


def test_cdr_has_the_little_endian_encapsulation_header_and_round_trips() -> None:
    raw = m.encode(m.odometry(12.25, "odom", "base_link", 1.0, -2.0, 0.5, 0.3, 0.0, -0.1), m.ODOMETRY)
    assert raw[:4] == b"\x00\x01\x00\x00"
    o = m.decode(raw, m.ODOMETRY, where="/pioneer/odom")
    assert (o.header.stamp.sec, o.header.stamp.nanosec) == (12, 250_000_000)
    assert m.quaternion_yaw(o.pose.pose.orientation) == pytest.approx(0.5)
    assert (o.twist.twist.linear.x, o.twist.twist.angular.z) == (0.3, -0.1)


def test_malformed_cdr_names_the_topic_and_the_type() -> None:
    good = m.encode(m.twist(0.1, 0.0, 0.2), m.TWIST)
    with pytest.raises(m.CdrError, match=r"/pioneer/cmd_vel: malformed geometry_msgs/msg/Twist CDR \(20 bytes\)"):
        m.decode(good[:20], m.TWIST, where="/pioneer/cmd_vel")
    with pytest.raises(m.CdrError, match="encapsulation header is ffff0000"):
        m.decode(b"\xff\xff\x00\x00" + good[4:], m.TWIST, where="/pioneer/cmd_vel")


def test_names_refuse_what_ros_refuses() -> None:
    assert dds_type_name("geometry_msgs/msg/Twist") == "geometry_msgs::msg::dds_::Twist_"
    with pytest.raises(ValueError, match="expected <package>/msg/<Name>"):
        dds_type_name("Twist")
    assert check_topic("/pioneer/sonar/range_0") == "/pioneer/sonar/range_0"
    for bad in ("pioneer/odom", "/pioneer//odom", "/1pioneer/odom", "/pioneer/odom/", ""):
        with pytest.raises(ValueError, match="fully qualified"):
            check_topic(bad)
    assert m.stamp(-1.0).sec == 0 and math.isclose(m.stamp_s(m.stamp(3.000000001)), 3.000000001)
