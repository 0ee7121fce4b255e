"""The contact margins that plans and the controller keep (config ``contact``), one place for
both, validated when they are read.

- ``contact.cop_margin_m`` [m]: each loaded foot's centre of pressure (CoP) stays at least this
  far inside its sole's edges. Done by **insetting the contact points**: the TO's and the
  controller's 4 force points sit this far inside the sole's corners, so every CoP their forces
  can make lies in the inset rectangle. An inset rather than a CoP constraint because it is the
  same set of feasible wrenches (4 points at the inset rectangle's corners span exactly it)
  with no extra rows, and the plan message's contact points stay where its forces act. The
  patch-edge constraint keeps using the real sole corners: the whole foot must fit.
- ``contact.friction_use_max`` (0, 1]: the share of the friction pyramid
  (``contact.friction_coefficient``, 4 facets) that plans and the controller may use: each
  tangent component within ``friction_use_max * mu * f_n``.

Bad values are refused with :class:`ContactMarginError`, naming the key and the value: a CoP
margin of half the sole's width or more leaves no CoP region, and a friction share outside
(0, 1] is no share.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lgrhp_core.config import ConfigError


class ContactMarginError(ConfigError):
    """A contact margin in the configuration that cannot be kept."""


@dataclass(frozen=True)
class ContactMargins:
    """``cop_margin_m`` [m], ``friction_use_max`` (0, 1], ``friction_coefficient`` the
    pyramid's mu; ``sole_half_size_m`` (half length, half width) of the sole [m]."""

    cop_margin_m: float
    friction_use_max: float
    friction_coefficient: float
    sole_half_size_m: tuple[float, float]

    @property
    def planned_friction_coefficient(self) -> float:
        """The pyramid's mu the TO and the controller use: ``friction_use_max * mu``."""
        return self.friction_use_max * self.friction_coefficient

    def contact_points_sole(self, corners_sole: np.ndarray) -> np.ndarray:
        """(4, 3) the force points: the sole corners ``corners_sole`` (4, 3) (sole frame, centred)
        moved ``cop_margin_m`` inward along x and y."""
        points = np.array(corners_sole, dtype=float, copy=True)
        points[:, :2] -= np.sign(points[:, :2]) * self.cop_margin_m
        return points


def contact_margins(cfg: dict | None = None, sole_half_size_m: tuple[float, float] | None = None) -> ContactMargins:
    """The configured margins (``cfg``: the whole configuration, default: the loaded one; the
    sole's half sizes default to the Talos model's), validated."""
    if cfg is None:
        from lgrhp_core.config import load_config

        cfg = load_config()
    if sole_half_size_m is None:
        from lgrhp_core.talos import load_talos

        foot = load_talos().foot
        sole_half_size_m = (foot.length_m / 2, foot.width_m / 2)
    contact = cfg["contact"]
    margin = _number(contact, "cop_margin_m", 0.0)
    share = _number(contact, "friction_use_max", 1.0)
    mu = _number(contact, "friction_coefficient", None)
    half = min(sole_half_size_m)
    if margin < 0 or margin >= half:
        raise ContactMarginError(
            f"contact.cop_margin_m = {margin} m leaves no centre-of-pressure region: it must be >= 0 and below half "
            f"the sole's width ({half:.3f} m; the sole is {2 * sole_half_size_m[0]:.3f} m x {2 * sole_half_size_m[1]:.3f} m)")
    if not 0.0 < share <= 1.0:
        raise ContactMarginError(f"contact.friction_use_max = {share} is outside (0, 1]: it is the share of the friction "
                                 "cone that plans and the controller may use")
    if mu <= 0:
        raise ContactMarginError(f"contact.friction_coefficient = {mu} must be positive")
    return ContactMargins(margin, share, mu, (float(sole_half_size_m[0]), float(sole_half_size_m[1])))


def _number(section: dict, key: str, default: float | None) -> float:
    value = section.get(key, default)
    if value is None:
        raise ContactMarginError(f"contact.{key} is missing")
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ContactMarginError(f"contact.{key} = {value!r} is not a number") from None
    if not math.isfinite(number):
        raise ContactMarginError(f"contact.{key} = {value!r} is not finite")
    return number
