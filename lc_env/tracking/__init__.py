"""Driving a planned lane change: vehicle models, a tracking controller, and N vehicles at once.

- :mod:`lc_env.tracking.vehicles`: the kinematic single-track (KS) and single-track (ST) models
  of CommonRoad's ``commonroad-vehicle-models`` (``vehiclemodels`` 3.0.2), vectorized in numpy,
  with the library's parameter sets of real cars (``vehicle="bmw320i"`` and the others). The
  library itself is only the reference the tests compare against: nothing here imports it.
- :mod:`lc_env.tracking.controller`: feedforward (optimal preview on the path's curvature)
  plus a discrete LQR with the steering angle as a state and its rate as the input.
- :mod:`lc_env.tracking.simulate`: :func:`~lc_env.tracking.simulate.track` drives N planned lane
  changes and returns what the vehicles did.

numpy and scipy only.
"""

from __future__ import annotations

from lc_env.tracking.vehicles import (
    GRAVITY,
    KINEMATIC_SPEED,
    KS_STATE,
    MODELS,
    ST_STATE,
    VEHICLES,
    VehicleParameters,
    acceleration_constraints,
    clamp_inputs,
    ks_dynamics,
    lateral_acceleration,
    normal_acceleration,
    rk4_step,
    st_dynamics,
    steering_constraints,
    vehicle_parameters,
)

__all__ = [
    "GRAVITY",
    "KINEMATIC_SPEED",
    "KS_STATE",
    "MODELS",
    "ST_STATE",
    "VEHICLES",
    "VehicleParameters",
    "acceleration_constraints",
    "clamp_inputs",
    "ks_dynamics",
    "lateral_acceleration",
    "normal_acceleration",
    "rk4_step",
    "st_dynamics",
    "steering_constraints",
    "vehicle_parameters",
]
