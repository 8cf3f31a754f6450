"""The world profiles\x27 sensor overrides (TOML), read by `WorldConfig.for_profile`."""
