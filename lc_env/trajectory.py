"""The cubic lane change of paper §II (eqs. 4–11), and the jerk-bounded quintic beside it.

A lane change starts aligned with the road at (0, 0) and ends aligned at (S_x, S_y). The lateral
offset is the cubic of eq. (6),

    y(x) = 3 S_y x² / S_x² − 2 S_y x³ / S_x³,     0 ≤ x ≤ S_x,

and, with a constant longitudinal speed v_x = V_s (the paper's assumption, §II.B), the lateral
acceleration is a_y(x) = v_x² y''(x) (eq. 7), linear in x with extrema ±6 S_y V_s² / S_x² at the
two ends (eq. 8).

Every function takes ``family="cubic"`` (the paper's, the default) or ``family="quintic"``,
y(x) = S_y (10r³ − 15r⁴ + 6r⁵) with r = x / S_x, whose a_y starts and ends at 0 and whose jerk
is finite; :mod:`lc_env.families` derives both families' constants.

Every function is vectorised: array arguments broadcast against each other with numpy's rules.
Units are SI: metres, m/s, m/s², m/s³, seconds. Outside the manoeuvre (x < 0 or x > S_x) the
vehicle is in its lane: y = 0 before, y = S_y after, and every derivative is 0.

Lateral jerk and the end-point steps
------------------------------------
For the cubic, a_y jumps from 0 to ±peak when the manoeuvre starts and ends: the cubic's curvature is not
continuous at its ends, so the true jerk there is a Dirac impulse of weight ±peak |a_y|.
:func:`lateral_jerk` therefore reports the finite *interior* jerk, −12 S_y v_x³ / S_x³ (constant
inside the manoeuvre, one-sided at x = 0 and x = S_x, zero outside), and
:func:`endpoint_accel_step` reports the size of the two steps separately (equal to the peak
|a_y| under constant speed). Consumers that need a single "jerk" figure should report both.
The quintic has no steps: its jerk 60 S_y v_x³ (1 − 6r + 6r²) / S_x³ is finite, largest in
magnitude at the ends, and :func:`endpoint_accel_step` is 0 for it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from lc_env.bounds import ACCEL_LIMIT, LANE_WIDTH, LENGTH, SPEED
from lc_env.constants import DEFAULT_LANE_WIDTH
from lc_env.families import FAMILIES, Family
from lc_env.families import family as _family
from lc_env.validation import as_float_array, require_int, require_positive

__all__ = [
    "MAX_SAMPLES",
    "DEFAULT_LANE_WIDTH",
    "FAMILIES",
    "peak_lateral_jerk",
    "rms_lateral_jerk",
    "rms_lateral_accel",
    "coefficients",
    "lateral_offset",
    "lateral_slope",
    "lateral_curvature",
    "lateral_accel",
    "lateral_jerk",
    "interior_jerk_magnitude",
    "peak_lateral_accel",
    "endpoint_accel_step",
    "duration",
    "sx_for_peak_accel",
    "lane_change_figures_one",
    "Trajectory",
    "sample_trajectory",
]

MAX_SAMPLES = 10_000_000
"""Most samples of :func:`sample_trajectory` (a trajectory holds 9 float64 arrays: 0.7 GB)."""

SpeedProfile = Callable[[np.ndarray], np.ndarray]


def coefficients(
    sx: object, sy: object = DEFAULT_LANE_WIDTH, *, family: str | Family = "cubic"
) -> tuple[np.ndarray, ...]:
    """Polynomial coefficients (γ0, γ1, …) of y(x) = Σ γ_k x^k.

    Args:
        sx: longitudinal length S_x, m (> 0), any shape.
        sy: lateral displacement S_y, m (> 0), broadcastable with ``sx``.
        family: ``"cubic"`` (eq. 5) or ``"quintic"``.

    Returns:
        Arrays of the broadcast shape. Cubic, four: γ0 = γ1 = 0, γ2 = 3 S_y/S_x² (1/m),
        γ3 = −2 S_y/S_x³ (1/m²). Quintic, six: γ0 = γ1 = γ2 = 0, γ3 = 10 S_y/S_x³,
        γ4 = −15 S_y/S_x⁴, γ5 = 6 S_y/S_x⁵.
    """
    fam = _family(family)
    sx_a = LENGTH.check("sx", sx)
    sy_a = LANE_WIDTH.check("sy", sy)
    sx_a, sy_a = np.broadcast_arrays(sx_a, sy_a)
    zero = np.zeros_like(sx_a)
    if fam.name == "cubic":
        return zero, zero.copy(), 3.0 * sy_a / sx_a**2, -2.0 * sy_a / sx_a**3
    return (zero, zero.copy(), zero.copy(), 10.0 * sy_a / sx_a**3, -15.0 * sy_a / sx_a**4,
            6.0 * sy_a / sx_a**5)  # fmt: skip


def _unit(x: object, sx: object, sy: object) -> tuple[np.ndarray, ...]:
    """Validated arrays and the normalised position u = x / S_x clipped to [0, 1]."""
    x_a = as_float_array("x", x)
    sx_a = LENGTH.check("sx", sx)
    sy_a = LANE_WIDTH.check("sy", sy)
    u = x_a / sx_a
    inside = (u >= 0.0) & (u <= 1.0)
    return x_a, sx_a, sy_a, np.clip(u, 0.0, 1.0), inside


def lateral_offset(
    x: object, sx: object, sy: object = DEFAULT_LANE_WIDTH, *, family: str | Family = "cubic"
) -> np.ndarray:
    """Lateral offset y(x) (eq. 6 for the cubic), m. ``x`` is the longitudinal position from
    the start, m.

    ``x < 0`` gives 0 and ``x > sx`` gives ``sy``: the vehicle is in its lane before and after.
    """
    fam = _family(family)
    _, _, sy_a, u, _ = _unit(x, sx, sy)
    return sy_a * fam.shape(u, 0)


def lateral_slope(
    x: object, sx: object, sy: object = DEFAULT_LANE_WIDTH, *, family: str | Family = "cubic"
) -> np.ndarray:
    """First derivative dy/dx (dimensionless, the tangent of the heading). Zero outside [0, S_x]."""
    fam = _family(family)
    _, sx_a, sy_a, u, inside = _unit(x, sx, sy)
    return np.where(inside, sy_a / sx_a * fam.shape(u, 1), 0.0)


def lateral_curvature(
    x: object, sx: object, sy: object = DEFAULT_LANE_WIDTH, *, family: str | Family = "cubic"
) -> np.ndarray:
    """Second derivative d²y/dx², 1/m. Zero outside [0, S_x]; one-sided at the ends (the
    quintic's is 0 there)."""
    fam = _family(family)
    _, sx_a, sy_a, u, inside = _unit(x, sx, sy)
    return np.where(inside, sy_a / sx_a**2 * fam.shape(u, 2), 0.0)


def lateral_accel(
    x: object,
    sx: object,
    speed: object,
    sy: object = DEFAULT_LANE_WIDTH,
    *,
    family: str | Family = "cubic",
) -> np.ndarray:
    """Lateral acceleration a_y(x) = v_x² d²y/dx² of eq. (7), m/s², at constant ``speed`` (m/s)."""
    v = SPEED.check("speed", speed)
    return v**2 * lateral_curvature(x, sx, sy, family=family)


def lateral_jerk(
    x: object,
    sx: object,
    speed: object,
    sy: object = DEFAULT_LANE_WIDTH,
    *,
    family: str | Family = "cubic",
) -> np.ndarray:
    """Lateral jerk v_x³ d³y/dx³, m/s³, at constant ``speed``; zero outside [0, S_x].

    Cubic: the interior jerk −12 S_y v_x³ / S_x³, constant (one-sided at the ends); the steps of
    a_y at the two ends are impulses, not finite jerk (:func:`endpoint_accel_step`, module notes).
    Quintic: 60 S_y v_x³ (1 − 6r + 6r²) / S_x³, finite everywhere.
    """
    fam = _family(family)
    _, sx_a, sy_a, u, inside = _unit(x, sx, sy)
    if fam.name == "cubic":  # the constant, in interior_jerk_magnitude's operation order
        return np.where(inside, -interior_jerk_magnitude(sx_a, speed, sy_a), 0.0)
    v = SPEED.check("speed", speed)
    return np.where(inside, v**3 * sy_a / sx_a**3 * fam.shape(u, 3), 0.0)


def interior_jerk_magnitude(
    sx: object, speed: object, sy: object = DEFAULT_LANE_WIDTH
) -> np.ndarray:
    """|interior lateral jerk| 12 S_y V_s³ / S_x³, m/s³, at constant ``speed`` (m/s).

    The magnitude of :func:`lateral_jerk` inside the manoeuvre (the module notes explain the
    end-point steps, which this does not include).
    """
    sx_a = LENGTH.check("sx", sx)
    v = SPEED.check("speed", speed)
    sy_a = LANE_WIDTH.check("sy", sy)
    return 12.0 * sy_a * v**3 / sx_a**3


def _scaled(c: float, k: int, sx: object, speed: object, sy: object) -> np.ndarray:
    """c S_y V^k / S_x^k, validated: every constant-speed figure of a family has this form."""
    sx_a = LENGTH.check("sx", sx)
    v = SPEED.check("speed", speed)
    sy_a = LANE_WIDTH.check("sy", sy)
    return c * sy_a * v**k / sx_a**k


def peak_lateral_jerk(
    sx: object, speed: object, sy: object = DEFAULT_LANE_WIDTH, *, family: str | Family = "cubic"
) -> np.ndarray:
    """Peak |lateral jerk|, m/s³, at constant ``speed``: 60 S_y V³ / S_x³ for the quintic (at its
    ends), the interior 12 S_y V³ / S_x³ for the cubic (whose ends are impulses)."""
    return _scaled(_family(family).peak_jerk, 3, sx, speed, sy)


def rms_lateral_jerk(
    sx: object, speed: object, sy: object = DEFAULT_LANE_WIDTH, *, family: str | Family = "cubic"
) -> np.ndarray:
    """RMS lateral jerk over the lane change (in time, at constant ``speed``), m/s³: 12√5 S_y V³
    / S_x³ for the quintic, 12 S_y V³ / S_x³ inside the cubic (impulses excluded)."""
    return _scaled(_family(family).rms_jerk, 3, sx, speed, sy)


def rms_lateral_accel(
    sx: object, speed: object, sy: object = DEFAULT_LANE_WIDTH, *, family: str | Family = "cubic"
) -> np.ndarray:
    """RMS a_y over the lane change (in time, at constant ``speed``), m/s²: 2√3 S_y V² / S_x²
    for the cubic, √(120/7) S_y V² / S_x² for the quintic."""
    return _scaled(_family(family).rms_accel, 2, sx, speed, sy)


def peak_lateral_accel(
    sx: object,
    speed: object,
    sy: object = DEFAULT_LANE_WIDTH,
    speed_end: object = None,
    *,
    family: str | Family = "cubic",
) -> np.ndarray:
    """Peak |a_y| of eq. (8): c S_y max(V_s², V_f²) / S_x², m/s², with c = 6 for the cubic and
    10/√3 for the quintic.

    Args:
        sx: longitudinal length S_x, m (> 0).
        speed: speed at the start V_s, m/s (> 0).
        sy: lateral displacement S_y, m (> 0).
        speed_end: speed at the end V_f, m/s; defaults to V_s (paper §III.A).
        family: ``"cubic"`` or ``"quintic"``.
    """
    fam = _family(family)
    sx_a = LENGTH.check("sx", sx)
    v = SPEED.check("speed", speed)
    sy_a = LANE_WIDTH.check("sy", sy)
    v2 = v**2 if speed_end is None else np.maximum(v**2, SPEED.check("speed_end", speed_end) ** 2)
    return fam.peak_accel * sy_a * v2 / sx_a**2


def endpoint_accel_step(
    sx: object, speed: object, sy: object = DEFAULT_LANE_WIDTH, *, family: str | Family = "cubic"
) -> np.ndarray:
    """Size of the a_y step at each end of the manoeuvre, m/s²: the peak |a_y| for the cubic,
    0 for the quintic (whose a_y starts and ends at 0)."""
    fam = _family(family)
    peak = peak_lateral_accel(sx, speed, sy, family=fam)
    return peak if fam.end_step else np.zeros_like(peak)


def sx_for_peak_accel(
    speed: object, a_lim: object, sy: object = DEFAULT_LANE_WIDTH, *, family: str | Family = "cubic"
) -> np.ndarray:
    """The S_x at which the peak |a_y| equals ``a_lim``: sqrt(c S_y V_s² / a_lim), m (c = 6 for
    the cubic, eq. 8; 10/√3 for the quintic).

    Any shorter lane change exceeds ``a_lim``; any longer one stays below it.
    """
    fam = _family(family)
    v = SPEED.check("speed", speed)
    a = ACCEL_LIMIT.check("a_lim", a_lim)
    sy_a = LANE_WIDTH.check("sy", sy)
    return v * np.sqrt(fam.peak_accel * sy_a / a)


def lane_change_figures_one(
    sx: float, speed: float, sy: float, family: Family | None = None
) -> tuple[float, float, float]:
    """(duration s, peak |a_y| m/s², peak |jerk| m/s³) of one constant-speed lane change.

    The scalar fast path of :func:`duration`, :func:`peak_lateral_accel` and
    :func:`peak_lateral_jerk` for the environment's per-episode scoring: plain Python floats,
    inputs trusted to be valid (the caller validated them, and passes a :class:`Family` or None
    for the cubic), no numpy allocation. Same formulas in the same order (``**`` may round
    differently in ``math`` and numpy: a test checks agreement to a few ulps).
    """
    c_a, c_j = (6.0, 12.0) if family is None else (family.peak_accel, family.peak_jerk)
    return (
        sx / speed,
        c_a * sy * (speed * speed) / (sx * sx),
        c_j * sy * speed**3 / sx**3,
    )


# Gauss–Legendre nodes on [0, 1]; the integrand of eq. (10) is smooth, so a fixed rule converges fast.
def _gauss_legendre(n: int) -> tuple[np.ndarray, np.ndarray]:
    nodes, weights = np.polynomial.legendre.leggauss(n)
    return 0.5 * (nodes + 1.0), 0.5 * weights


def duration(
    sx: object,
    speed: object,
    sy: object = DEFAULT_LANE_WIDTH,
    *,
    longitudinal_speed: SpeedProfile | None = None,
    n_nodes: int = 64,
    family: str | Family = "cubic",
) -> np.ndarray:
    """Lane-change duration T = t(S_x) of eqs. (10)–(11), s.

    With the default constant longitudinal speed v_x = ``speed`` the integrand of eq. (10)
    reduces to 1 / v_x (because v_y = v_x dy/dx, so v = v_x sqrt(1 + y'²) cancels ds/dx), and the
    integral is S_x / V_s exactly; that closed form is returned. Given a longitudinal-speed
    profile the integral is evaluated by Gauss–Legendre quadrature.

    Args:
        sx: longitudinal length S_x, m (> 0).
        speed: start speed V_s, m/s (> 0); used only when ``longitudinal_speed`` is None.
        sy: lateral displacement S_y, m (> 0).
        longitudinal_speed: optional callable v_x(x) in m/s. It receives positions of shape
            ``broadcast(sx, speed, sy).shape + (n_nodes,)`` in metres and must return positive
            speeds of a broadcastable shape.
        n_nodes: quadrature nodes for the profile case.
        family: ``"cubic"`` or ``"quintic"`` (matters only with a speed profile).

    Returns:
        Duration in seconds, of the broadcast shape of the arguments.
    """
    fam = _family(family)
    sx_a = LENGTH.check("sx", sx)
    v = SPEED.check("speed", speed)
    sy_a = LANE_WIDTH.check("sy", sy)
    if longitudinal_speed is None:
        return np.broadcast_to(
            sx_a / v, np.broadcast_shapes(sx_a.shape, v.shape, sy_a.shape)
        ).copy()
    if n_nodes < 2:
        raise ValueError(f"n_nodes must be >= 2, got {n_nodes!r}")
    sx_b, _, sy_b = np.broadcast_arrays(sx_a, v, sy_a)
    u, w = _gauss_legendre(n_nodes)
    x = sx_b[..., None] * u
    slope = sy_b[..., None] / sx_b[..., None] * fam.shape(u, 1)
    vx = as_float_array("longitudinal_speed(x)", longitudinal_speed(x))
    if (vx <= 0).any():
        raise ValueError("longitudinal_speed(x) must be > 0 m/s along the whole manoeuvre")
    vy = vx * slope
    integrand = np.sqrt(1.0 + slope**2) / np.sqrt(vx**2 + vy**2)
    return sx_b * np.sum(integrand * w, axis=-1)


@dataclass(frozen=True)
class Trajectory:
    """A time-sampled lane change. Every field has shape (n,).

    Attributes:
        t: time since the start, s.
        x, y: longitudinal and lateral position from the start, m.
        vx, vy: longitudinal and lateral speed, m/s.
        ax, ay: longitudinal and lateral acceleration, m/s² (ax = 0 at constant speed).
        jerk: lateral jerk, m/s³ (the cubic's interior jerk: see the module notes on its
            end-point steps).
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    ax: np.ndarray
    ay: np.ndarray
    jerk: np.ndarray

    @property
    def heading(self) -> np.ndarray:
        """Heading angle relative to the road, rad."""
        return np.arctan2(self.vy, self.vx)


def sample_trajectory(
    sx: float,
    speed: float,
    sy: float = DEFAULT_LANE_WIDTH,
    *,
    dt: float | None = None,
    n: int = 201,
    family: str | Family = "cubic",
) -> Trajectory:
    """Sample one constant-speed lane change in time, from t = 0 to T = S_x / V_s inclusive.

    Args:
        sx: longitudinal length S_x, m (> 0).
        speed: constant longitudinal speed V_s, m/s (> 0).
        sy: lateral displacement S_y, m (> 0); negative lane changes are obtained by negating y.
        dt: time step, s. If given, samples are 0, dt, 2 dt, … and T is appended; overrides ``n``
            (at most :data:`MAX_SAMPLES` samples).
        n: number of evenly spaced samples when ``dt`` is None (2 to :data:`MAX_SAMPLES`).
        family: ``"cubic"`` or ``"quintic"``.
    """
    fam = _family(family)
    sx_f = float(LENGTH.check("sx", sx))
    v = float(SPEED.check("speed", speed))
    sy_f = float(LANE_WIDTH.check("sy", sy))
    T = sx_f / v
    if dt is not None:
        dt_f = float(require_positive("dt", dt))
        if not T / dt_f < MAX_SAMPLES:  # (T / dt may overflow to inf: refused too)
            raise ValueError(
                f"dt={dt_f!r} s gives more than MAX_SAMPLES={MAX_SAMPLES} samples over the "
                f"{T!r} s lane change; use a coarser step"
            )
        t = np.arange(0.0, T, dt_f)
        t = np.append(t, T) if t[-1] < T else t
    else:
        t = np.linspace(0.0, T, require_int("n", n, minimum=2, maximum=MAX_SAMPLES))
    x = v * t
    return Trajectory(
        t=t,
        x=x,
        y=lateral_offset(x, sx_f, sy_f, family=fam),
        vx=np.full_like(t, v),
        vy=v * lateral_slope(x, sx_f, sy_f, family=fam),
        ax=np.zeros_like(t),
        ay=lateral_accel(x, sx_f, v, sy_f, family=fam),
        jerk=lateral_jerk(x, sx_f, v, sy_f, family=fam),
    )
