"""The project configuration (``config/lgrhp.yaml``), loaded once.

For experiments, ``LGRHP_CONFIG_PATCH`` (a JSON object) is merged into it, key by key, e.g.
``LGRHP_CONFIG_PATCH='{"contact": {"friction_coefficient": 0.5}}'`` (the analysis of what binds,
:mod:`lgrhp_offline.binding`, runs each relaxation this way in a process of its own).
"""
from __future__ import annotations

import functools
import json
import os
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

PATCH_ENV = "LGRHP_CONFIG_PATCH"


class ConfigError(ValueError):
    """A configuration value that cannot be used (the message names its key and value); a node
    that meets one at start-up exits 2 with the message (:func:`lgrhp_ros.runtime.run_node`)."""


def _merge(base: dict, patch: dict) -> None:
    for key, value in patch.items():
        if isinstance(value, dict) and isinstance(base.get(key), dict):
            _merge(base[key], value)
        else:
            base[key] = value


def config_file() -> Path:
    """The configuration file: share/lgrhp_core/config/ of a colcon install, else the package's own."""
    from lgrhp_core.share import data_path

    return data_path("lgrhp_core", "config/lgrhp.yaml", Path(str(resources.files(__package__).joinpath("lgrhp.yaml"))))


def config_patch() -> str:
    """This process's ``LGRHP_CONFIG_PATCH`` ("" when unset): results record it with their command."""
    return os.environ.get(PATCH_ENV, "")


def patch_prefix() -> str:
    """The configuration patch of this run as a command's prefix (or nothing)."""
    patch = config_patch()
    return f"{PATCH_ENV}='{patch}' " if patch else ""


@functools.lru_cache(maxsize=1)
def load_config() -> dict[str, Any]:
    """Return the parsed project configuration (a fresh dict per process, do not mutate)."""
    text = config_file().read_text()
    cfg = yaml.safe_load(text)
    patch = os.environ.get(PATCH_ENV)
    if patch:
        try:
            _merge(cfg, json.loads(patch))
        except (json.JSONDecodeError, AttributeError) as exc:
            raise ValueError(f"{PATCH_ENV} is not a JSON object of configuration keys: {exc}") from None
    return cfg
