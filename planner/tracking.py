"""The ``--tracking`` and ``--actuator-lag`` flags that ``lc-planner benchmark``, ``datasets``
and ``train`` share, and the plain-data tracking settings they stand for."""

from __future__ import annotations

from typing import Any

from lc_env.validation import require_choice, require_float

__all__ = ["TRACKING_MODELS", "MAX_ACTUATOR_LAG", "checked_lag", "tracking_settings"]

TRACKING_MODELS = ("none", "ks", "st")
"""``tracking``'s values: no tracking (the planned curve is scored), or the vehicle model the
lane changes are driven on (:mod:`lc_env.tracking`)."""

MAX_ACTUATOR_LAG = 1.0
"""Longest steering lag (s) the tracking controller takes
(:class:`lc_env.tracking.controller.ControllerConfig`)."""


def checked_lag(tracking: str, actuator_lag: object) -> float:
    """``actuator_lag`` (s) checked against ``tracking``: a float in [0, 1] s, never −0.0, and
    0 unless a vehicle is tracked. Raises ``ValueError`` naming the flag."""
    require_choice("tracking", tracking, TRACKING_MODELS)
    lag = require_float("actuator_lag", actuator_lag, 0.0, MAX_ACTUATOR_LAG) + 0.0
    if tracking == "none" and lag != 0:
        raise ValueError(
            f"--actuator-lag {lag:g} needs --tracking ks or st "
            "(the lag is the tracked vehicle's; --tracking is none)"
        )
    return lag


def tracking_settings(tracking: str, actuator_lag: float) -> dict[str, Any] | None:
    """The tracking settings as plain data (``lc_env.tracking.simulate.tracking_config`` takes
    them back), None for ``"none"``: the model, the BMW 320i by name, and the default
    controller with ``actuator_lag`` (s)."""
    lag = checked_lag(tracking, actuator_lag)
    if tracking == "none":
        return None
    from lc_env.tracking.simulate import TrackingConfig
    from lc_env.validation import config_to_dict

    cfg = TrackingConfig(model=tracking, controller={"actuator_lag": lag})
    out = config_to_dict(cfg)
    out["vehicle"] = cfg.vehicle.name  # the named set (bmw320i), not its 19 numbers
    return out
