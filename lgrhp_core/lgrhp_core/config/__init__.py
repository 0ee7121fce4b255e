"""The project configuration (``config/lgrhp.yaml``), loaded once."""
from __future__ import annotations

import functools
from importlib import resources
from typing import Any

import yaml


@functools.lru_cache(maxsize=1)
def load_config() -> dict[str, Any]:
    """Return the parsed project configuration (a fresh dict per process, do not mutate)."""
    text = resources.files(__package__).joinpath("lgrhp.yaml").read_text()
    return yaml.safe_load(text)
