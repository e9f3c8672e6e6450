"""``lc-planner plan``: the optimal (or a model's) lane change for one scenario."""

from __future__ import annotations

import argparse

from lc_env.constants import DEFAULT_LANE_WIDTH, REPRESENTATIVE_CASE, REPRESENTATIVE_SPEED_KMH

# The defaults are the representative case of paper §IV.D.2.
_, _SX_MIN, _SX_MAX = REPRESENTATIVE_CASE


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "plan",
        help="plan one lane change",
        description=(
            "Plan one lane change and print S_x, duration and peak lateral acceleration. "
            "Defaults to the paper's representative case (§IV.D.2). With --model oracle (the "
            "default) every profile's optimum is shown."
        ),
    )
    p.add_argument(
        "--speed-kmh",
        type=float,
        default=REPRESENTATIVE_SPEED_KMH,
        help="ego speed at the start, km/h (default: %(default)s)",
    )
    p.add_argument(
        "--sx-min",
        type=float,
        default=_SX_MIN,
        help="shortest feasible longitudinal length, m (default: %(default)s)",
    )
    p.add_argument(
        "--sx-max",
        type=float,
        default=_SX_MAX,
        help="longest feasible longitudinal length, m (default: %(default)s)",
    )
    p.add_argument(
        "--lane-width",
        type=float,
        default=DEFAULT_LANE_WIDTH,
        help="lateral displacement S_y, m (default: %(default)s)",
    )
    p.add_argument(
        "--model",
        default="oracle",
        help="'oracle' (all profiles), or a planner name or path (default: %(default)s)",
    )
    p.set_defaults(func=run)


def _load_model(model: str):
    from pathlib import Path

    from planner.catalog import available_pretrained, load, load_pretrained

    if model in available_pretrained():
        return load_pretrained(model)
    if Path(model).exists():
        return load(model)
    raise ValueError(
        f"--model: unknown model {model!r}; give oracle, a path to a saved planner, or one of "
        f"{', '.join(available_pretrained())}"
    )


def run(args: argparse.Namespace) -> int:
    from lc_env.constants import kmh_to_mps
    from lc_env.validation import require_ordered_range, require_positive
    from planner.decisions import model_decision, oracle_decisions

    speed = kmh_to_mps(float(require_positive("--speed-kmh", args.speed_kmh)))
    require_ordered_range("--sx-min", args.sx_min, "--sx-max", args.sx_max)
    require_positive("--sx-min", args.sx_min)
    require_positive("--lane-width", args.lane_width)
    case = (speed, args.sx_min, args.sx_max, args.lane_width)
    print(
        f"scenario: V_s = {args.speed_kmh:.2f} km/h ({speed:.3f} m/s), "
        f"S_x in [{args.sx_min:.2f}, {args.sx_max:.2f}] m, S_y = {args.lane_width:.2f} m"
    )
    if args.model == "oracle":
        rows = oracle_decisions(*case)
    else:
        model = _load_model(args.model)
        name = args.model if len(args.model) < 18 else str(model.name)
        rows = [model_decision(model, name, *case)]
    print(f"{'policy':<18}{'a_lim m/s2':>11}{'S_x m':>10}{'T s':>8}{'peak |a_y| m/s2':>17}  note")
    for r in rows:
        limit = "-" if r.a_lim is None else f"{r.a_lim:.3f}"
        print(f"{r.policy:<18}{limit:>11}{r.sx:>10.2f}{r.duration:>8.3f}{r.peak:>17.3f}  {r.note}")
    return 0
