"""Typed configuration: defaults, TOML loading, validation errors that name the key."""

import pytest

from groundnav.config import Config, ConfigError, LinkConfig, config_from_dict, load_config, with_overrides


def test_defaults_match_the_conventions():
    config = load_config()
    assert config.link.url == "udpin:127.0.0.1:14550"  # localhost only (was 0.0.0.0: every interface)
    assert config.link.source_system == 255 and config.link.mavlink2
    assert config.link.heartbeat_period_s == 1.0 and config.link.heartbeat_timeout_s == 3.0
    assert config.log.enabled and config.log.log_dir == "logs"
    assert config.health.ratio_amber == 0.5 and config.health.ratio_red == 1.0


def test_toml_file_overrides_defaults(tmp_path):
    path = tmp_path / "groundnav.toml"
    path.write_text('[link]\nurl = "tcp:127.0.0.1:5760"\nheartbeat_timeout_s = 5\n[health]\nratio_red = 0.8\n')
    config = load_config(path)
    assert config.link.url == "tcp:127.0.0.1:5760" and config.link.heartbeat_timeout_s == 5.0
    assert config.health.ratio_red == 0.8 and config.command == Config().command


@pytest.mark.parametrize(("data", "message"), [
    ({"lnk": {}}, "unknown table.*lnk"),
    ({"link": {"urll": "x"}}, "unknown key.*urll"),
    ({"link": {"source_system": "255"}}, "link.source_system: expected int"),
    ({"link": {"source_system": 0}}, "link.source_system must be 1-255"),
    ({"link": {"heartbeat_timeout_s": -1.0}}, "link.heartbeat_timeout_s must be a finite number > 0"),
    ({"health": {"ratio_red": 0.3}}, "health.ratio_red must exceed ratio_amber"),
    ({"log": {"enabled": "yes"}}, "log.enabled: expected bool"),
])
def test_bad_values_name_the_key(data, message):
    with pytest.raises(ConfigError, match=message):
        config_from_dict(data)


def test_unreadable_or_malformed_file(tmp_path):
    with pytest.raises(ConfigError, match="missing.toml"):
        load_config(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[link\n")
    with pytest.raises(ConfigError, match="bad.toml"):
        load_config(bad)


def test_configs_are_frozen_and_overrides_copy():
    config = Config()
    with pytest.raises(AttributeError):
        config.link.url = "x"  # type: ignore[misc]
    changed = with_overrides(config, link={"url": "udpout:127.0.0.1:14550"})
    assert changed.link.url == "udpout:127.0.0.1:14550" and config.link.url == LinkConfig.url
