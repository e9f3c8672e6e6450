"""Driver profiles: a preference is a peak lateral-acceleration limit (paper §IV.B).

The three named profiles follow the paper (after Ksander et al. [17]): ``baseline`` 0.12 g,
``comfort`` 0.03 g and ``mobility`` 0.30 g, with g = 9.81 m/s².
"""

from __future__ import annotations

from types import MappingProxyType

import numpy as np

from lc_env.bounds import ACCEL_LIMIT
from lc_env.constants import G

__all__ = ["G", "PROFILE_LIMITS_G", "PROFILE_LIMITS", "PROFILES", "profile_limit"]

PROFILE_LIMITS_G = MappingProxyType({"baseline": 0.12, "comfort": 0.03, "mobility": 0.30})
"""Peak lateral-acceleration limit of each named profile, in units of g."""

PROFILE_LIMITS = MappingProxyType({k: v * G for k, v in PROFILE_LIMITS_G.items()})
"""Peak lateral-acceleration limit of each named profile, m/s²."""

PROFILES = tuple(PROFILE_LIMITS)
"""The named profiles, in the paper's order."""


def profile_limit(profile: str | float) -> float:
    """Lateral-acceleration limit in m/s² of a profile name, or a custom limit in
    :data:`lc_env.bounds.ACCEL_LIMIT`.

    Raises ``ValueError`` for an unknown name (listing the valid ones) or a limit that is not
    a finite number in the bound. A bool is refused too: ``True`` would otherwise pass as
    1.0 m/s².
    """
    expected = f"profile must be one of {', '.join(PROFILES)} or a limit in {ACCEL_LIMIT.text()}"
    if isinstance(profile, (bool, np.bool_)) or getattr(profile, "dtype", None) == np.bool_:
        raise ValueError(f"{expected}, got the bool {profile!r}")
    if isinstance(profile, str):
        if profile not in PROFILE_LIMITS:
            raise ValueError(f"{expected}, got {profile!r}")
        return PROFILE_LIMITS[profile]
    try:
        a_lim = float(profile)
    except (TypeError, ValueError):
        raise ValueError(f"{expected}, got {profile!r}") from None
    if not ACCEL_LIMIT.contains(a_lim):  # (False for NaN and ±inf)
        raise ValueError(f"{expected}, got {profile!r}")
    return a_lim
