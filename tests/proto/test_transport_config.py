"""Which Zenoh file a session is built on, and how its paths are read (ais.proto.transport)."""

from __future__ import annotations

import json

import pytest

from ais.proto.transport import CONFIG_ENV, DEFAULT_MAX_MESSAGE_BYTES, clean_zenoh_error, session_config


def _file(path, body: dict) -> str:
    path.write_text(json.dumps(body))
    return str(path)


def _get(conf, key: str):
    return json.loads(conf.get_json(key))


def test_relative_paths_are_taken_relative_to_the_file(tmp_path, monkeypatch):
    (tmp_path / "certs").mkdir()
    (tmp_path / "certs" / "ca.pem").write_text("x")
    conf_file = _file(tmp_path / "c.json5", {"transport": {"link": {"tls": {"root_ca_certificate": "certs/ca.pem"}}}})
    monkeypatch.chdir("/")
    conf = session_config(mode="client", connect=["tls/127.0.0.1:1"], config_file=conf_file)
    assert _get(conf, "transport/link/tls/root_ca_certificate") == str(tmp_path / "certs" / "ca.pem")
    assert _get(conf, "mode") == "client" and _get(conf, "connect/endpoints") == ["tls/127.0.0.1:1"]
    assert _get(conf, "scouting/multicast/enabled") is False


def test_a_missing_file_named_in_the_file_is_an_error_naming_both(tmp_path):
    conf_file = _file(tmp_path / "c.json5", {"transport": {"auth": {"usrpwd": {"dictionary_file": "pw.txt"}}}})
    with pytest.raises(ValueError, match=r"c\.json5: transport/auth/usrpwd/dictionary_file 'pw.txt': no such file"):
        session_config(mode="router", listen=["tcp/127.0.0.1:1"], config_file=conf_file)


def test_zenoh_config_is_the_default_and_an_explicit_file_wins(tmp_path, monkeypatch):
    env_file = _file(tmp_path / "env.json5", {"queries_default_timeout": 1234})
    own = _file(tmp_path / "own.json5", {"queries_default_timeout": 4321})
    monkeypatch.setenv(CONFIG_ENV, env_file)
    assert _get(session_config(mode="client"), "queries_default_timeout") == 1234
    assert _get(session_config(mode="client", config_file=own), "queries_default_timeout") == 4321
    assert _get(session_config(mode="client", use_env=False), "queries_default_timeout") != 1234
    monkeypatch.setenv(CONFIG_ENV, str(tmp_path / "gone.json5"))
    with pytest.raises(ValueError, match=r"gone\.json5 \(from \$ZENOH_CONFIG\): no such file"):
        session_config(mode="client")


def test_the_options_are_laid_over_the_file(tmp_path):
    conf_file = _file(tmp_path / "c.json5", {"mode": "peer", "connect": {"endpoints": ["tcp/10.0.0.1:7447"]},
                                             "scouting": {"multicast": {"enabled": True}}})
    conf = session_config(mode="client", connect=["tcp/127.0.0.1:7447"], config_file=conf_file)
    assert _get(conf, "mode") == "client" and _get(conf, "connect/endpoints") == ["tcp/127.0.0.1:7447"]
    assert _get(conf, "scouting/multicast/enabled") is False


def test_an_endpoint_with_a_port_out_of_range_is_named():
    for ep in ("tcp/127.0.0.1:99999", "tcp/127.0.0.1:x", "tcp/127.0.0.1"):
        with pytest.raises(ValueError, match=f"endpoint '{ep}': the port"):
            session_config(mode="router", listen=[ep])


def test_sessions_take_in_at_most_4_mib_a_message_unless_told_otherwise(tmp_path):
    conf = session_config(mode="client", connect=["tcp/127.0.0.1:7447"])
    assert json.loads(conf.get_json("transport/link/rx/max_message_size")) == DEFAULT_MAX_MESSAGE_BYTES == 4 << 20
    conf = session_config(mode="client", connect=["tcp/127.0.0.1:7447"], max_message_bytes=1 << 20)
    assert json.loads(conf.get_json("transport/link/rx/max_message_size")) == 1 << 20
    f = tmp_path / "z.json5"
    f.write_text('{transport: {link: {rx: {max_message_size: 2097152}}}}')
    conf = session_config(mode="client", connect=["tcp/127.0.0.1:7447"], config_file=f)
    assert json.loads(conf.get_json("transport/link/rx/max_message_size")) == 2097152  # the file's wins
    with pytest.raises(ValueError, match="--max-message"):
        session_config(mode="client", max_message_bytes=10)


def test_zenoh_errors_lose_their_rust_source_locations():
    err = RuntimeError("Unable to connect to any of [Single(tls/localhost:1)]!  at /root/.cargo/git/checkouts/"
                       "zenoh-9c599d5ef3e0480e/cc83980/zenoh/src/net/runtime/orchestrator.rs:447.")
    assert clean_zenoh_error(err) == "Unable to connect to any of [Single(tls/localhost:1)]!"


def test_shared_memory_is_off_unless_a_file_names_it(tmp_path):
    # On, a same-host peer's 16 MiB segment stays mapped after its session: see test_flood_memory.
    assert _get(session_config(mode="router", listen=["tcp/127.0.0.1:1"]), "transport/shared_memory/enabled") is False
    other = _file(tmp_path / "o.json5", {"queries_default_timeout": 1234})
    assert _get(session_config(mode="client", config_file=other), "transport/shared_memory/enabled") is False
    own = _file(tmp_path / "shm.json5", {"transport": {"shared_memory": {"enabled": True}}})
    assert _get(session_config(mode="client", config_file=own), "transport/shared_memory/enabled") is True
