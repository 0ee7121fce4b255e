"""Shared planner test fixtures: compiled formulations are built once per session."""
from __future__ import annotations

import pytest

from lgrhp_planner.to.formulation import baseline, lgrhp


@pytest.fixture(scope="session")
def lgrhp_to():
    return lgrhp().build()


@pytest.fixture(scope="session")
def baseline1_to():
    return baseline(1).build()


@pytest.fixture(scope="session")
def baseline3_to():
    return baseline(3).build()
