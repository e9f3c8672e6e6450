"""``lc-planner plan``: the optimal (or a model's) lane change for one scenario."""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from typing import TYPE_CHECKING

from lc_env.constants import (
    DEFAULT_LANE_WIDTH,
    REPRESENTATIVE_CASE,
    REPRESENTATIVE_SPEED_KMH,
    kmh_to_mps,
)
from lc_env.validation import require_ordered_range, require_positive
from planner.arguments import add_arguments, arg, from_namespace

if TYPE_CHECKING:
    from planner.catalog import Policy

# The defaults are the representative case of paper §IV.D.2.
_, _SX_MIN, _SX_MAX = REPRESENTATIVE_CASE


@dataclass(frozen=True)
class Args:
    """The flags of ``lc-planner plan``: one scenario and who plans it; validated on
    construction (messages name the flags).

    Attributes:
        speed_kmh: ego speed at the start, km/h (default: paper §IV.D.2's representative case).
        sx_min, sx_max: the feasible range of the longitudinal length S_x, m.
        lane_width: lateral displacement S_y, m.
        model: ``"oracle"`` (every profile's optimum), or a shipped or registered model name
            or an artifact directory, a planner's or an SB3 agent's
            (:func:`planner.catalog.resolve`).
    """

    speed_kmh: float = arg(REPRESENTATIVE_SPEED_KMH, "ego speed at the start, km/h")
    sx_min: float = arg(_SX_MIN, "shortest feasible longitudinal length, m")
    sx_max: float = arg(_SX_MAX, "longest feasible longitudinal length, m")
    lane_width: float = arg(DEFAULT_LANE_WIDTH, "lateral displacement S_y, m")
    model: str = arg(
        "oracle",
        "'oracle' (all profiles), or a model name or artifact directory",
        metavar="NAME|DIR",
    )

    def __post_init__(self) -> None:
        require_positive("--speed-kmh", self.speed_kmh)
        require_ordered_range("--sx-min", self.sx_min, "--sx-max", self.sx_max)
        require_positive("--sx-min", self.sx_min)
        require_positive("--lane-width", self.lane_width)
        if not isinstance(self.model, str):
            raise ValueError(f"--model must be a name or a path, got {self.model!r}")

    @property
    def speed(self) -> float:
        """Ego speed at the start, m/s."""
        return kmh_to_mps(float(self.speed_kmh))


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``plan`` and its flags (:class:`Args`) to the subcommands ``sub``."""
    p = sub.add_parser(
        "plan",
        help="plan one lane change",
        description=(
            "Plan one lane change and print S_x, duration and peak lateral acceleration. "
            "Defaults to the paper's representative case (§IV.D.2). With --model oracle (the "
            "default) every profile's optimum is shown."
        ),
    )
    add_arguments(p, Args)
    p.set_defaults(func=run)


def _load_model(model: str) -> Policy:
    """The model ``--model`` names, through the one resolver (a planner loads numpy only)."""
    from planner.catalog import resolve

    return resolve(model, "--model", also=("oracle",))


def run(ns: argparse.Namespace) -> int:
    """Print the scenario and each policy's lane change (S_x in m, T in s, a_y in m/s²)."""
    from planner.decisions import model_decision, oracle_decisions

    args = from_namespace(Args, ns)
    speed = args.speed
    case = (speed, args.sx_min, args.sx_max, args.lane_width)
    if args.model == "oracle":
        rows = oracle_decisions(*case)
    else:  # resolved before anything is printed: a bad --model prints its error line only
        model = _load_model(args.model)
        name = args.model if len(args.model) < 18 else str(model.name)
        rows = [model_decision(model, name, *case)]
    print(
        f"scenario: V_s = {args.speed_kmh:.2f} km/h ({speed:.3f} m/s), "
        f"S_x in [{args.sx_min:.2f}, {args.sx_max:.2f}] m, S_y = {args.lane_width:.2f} m"
    )
    w = max(18, *(len(r.policy) + 1 for r in rows))
    print(f"{'policy':<{w}}{'a_lim m/s2':>11}{'S_x m':>10}{'T s':>8}{'peak |a_y| m/s2':>17}  note")
    for r in rows:
        limit = "-" if r.a_lim is None else f"{r.a_lim:.3f}"
        print(f"{r.policy:<{w}}{limit:>11}{r.sx:>10.2f}{r.duration:>8.3f}{r.peak:>17.3f}  {r.note}")
    return 0
