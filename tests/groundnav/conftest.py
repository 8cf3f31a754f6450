"""Shared test setup for groundnav: the parameter cache goes to a temporary directory, never ~/.cache."""

import pytest


@pytest.fixture(autouse=True)
def _param_cache_dir(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("GROUNDNAV_CACHE_DIR", str(tmp_path_factory.mktemp("groundnav-cache")))
