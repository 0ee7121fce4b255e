"""The contact margins (lgrhp_core.margins): the inset force points, the planned friction
coefficient, and every bad value refused with its key and value named."""
from __future__ import annotations

import copy

import numpy as np
import pytest

from lgrhp_core.config import ConfigError, load_config
from lgrhp_core.margins import ContactMarginError, contact_margins
from lgrhp_core.talos import load_talos


def _cfg(**contact):
    cfg = copy.deepcopy(load_config())
    cfg["contact"].update(contact)
    return cfg


def test_inset_points_and_planned_friction():
    foot = load_talos().foot
    m = contact_margins(_cfg(cop_margin_m=0.02, friction_use_max=0.8))
    points = m.contact_points_sole(foot.corners_sole)
    # each corner 2 cm inside both edges: a 0.17 m x 0.09 m rectangle, centred as the sole
    np.testing.assert_allclose(np.abs(points[:, :2]), [[foot.length_m / 2 - 0.02, foot.width_m / 2 - 0.02]] * 4)
    np.testing.assert_array_equal(np.sign(points[:, :2]), np.sign(foot.corners_sole[:, :2]))
    np.testing.assert_array_equal(points[:, 2], foot.corners_sole[:, 2])
    assert m.planned_friction_coefficient == pytest.approx(0.8 * load_config()["contact"]["friction_coefficient"])
    # no margin: the sole's corners, the whole pyramid
    plain = contact_margins(_cfg(cop_margin_m=0.0, friction_use_max=1.0))
    np.testing.assert_array_equal(plain.contact_points_sole(foot.corners_sole), foot.corners_sole)


@pytest.mark.parametrize("contact, words", [
    ({"cop_margin_m": 0.065}, ["contact.cop_margin_m = 0.065 m", "no centre-of-pressure region", "0.065 m"]),
    ({"cop_margin_m": 0.2}, ["contact.cop_margin_m = 0.2 m"]),
    ({"cop_margin_m": -0.01}, ["contact.cop_margin_m = -0.01 m"]),
    ({"cop_margin_m": "two cm"}, ["contact.cop_margin_m = 'two cm' is not a number"]),
    ({"cop_margin_m": float("nan")}, ["contact.cop_margin_m", "not finite"]),
    ({"friction_use_max": 0.0}, ["contact.friction_use_max = 0.0 is outside (0, 1]"]),
    ({"friction_use_max": 1.2}, ["contact.friction_use_max = 1.2 is outside (0, 1]"]),
])
def test_bad_margins_are_refused_naming_key_and_value(contact, words):
    with pytest.raises(ContactMarginError) as err:
        contact_margins(_cfg(**contact))
    assert isinstance(err.value, ConfigError)
    for word in words:
        assert word in str(err.value)
