"""The table ``lc-planner train`` prints: RMSE and MAE per model, head and data (m)."""

from __future__ import annotations

__all__ = ["summary_rows", "table"]


def _fmt(m: dict | None, key: str) -> str:
    return f"{m[key]:9.3f}" if m else f"{'-':>9}"


def summary_rows(models: dict) -> list[dict]:
    """One row per (model, head, data) with val/test RMSE and MAE in metres."""
    rows = []
    for name, p in models.items():
        meta = p.metadata
        st = meta["stages"]
        mt = meta["metrics"]
        if p.kind == "single":
            rows.append(
                {
                    "model": name,
                    "head": "single",
                    "data": meta["data"]["train"]["profile"],
                    "val": mt["val"],
                    "test": mt.get("test"),
                    "epochs": st["stage1"]["epochs"],
                    "seconds": st["stage1"]["seconds"],
                    "tau": None,
                }
            )
            continue
        prof = meta["data"]["train"]["profile"]
        s2 = st["stage2"]
        s1 = st.get("stage1") or {}
        for head, dom, stage in (
            ("B", "baseline", s1),
            ("P", "personal", s2),
            ("gated", "personal", None),
            ("gated", "baseline", None),
        ):
            rows.append(
                {
                    "model": name,
                    "head": head if stage is not None else "gated",
                    "data": "baseline" if dom == "baseline" else prof,
                    "val": mt[f"{dom}_val"][head],
                    "test": mt.get(f"{dom}_test", {}).get(head),
                    "epochs": stage.get("epochs") if stage else None,
                    "seconds": stage.get("seconds") if stage else None,
                    "tau": p.tau if head == "gated" else None,
                }
            )
    return rows


def table(rows: list[dict]) -> str:
    """The rows of :func:`summary_rows` as a fixed-width text table with a legend."""
    w = max([14, *(len(r["model"]) + 2 for r in rows)])
    head = (
        f"{'model':<{w}}{'head':<7}{'data':<10}{'val RMSE':>9}{'val MAE':>9}"
        f"{'test RMSE':>10}{'test MAE':>9}{'clamped':>8}{'epochs':>7}{'time s':>8}{'tau':>6}"
    )
    lines = [head, "-" * len(head)]
    for r in rows:
        t = r["test"]
        epochs = "" if r["epochs"] is None else str(r["epochs"])
        seconds = "" if r["seconds"] is None else f"{r['seconds']:.1f}"
        tau = "" if r["tau"] is None else f"{r['tau']:.2f}"
        lines.append(
            f"{r['model']:<{w}}{r['head']:<7}{r['data']:<10}{_fmt(r['val'], 'rmse')}"
            f"{_fmt(r['val'], 'mae')} {_fmt(t, 'rmse')}{_fmt(t, 'mae')}"
            f"{(t or r['val'])['clamped']:>8}{epochs:>7}{seconds:>8}{tau:>6}"
        )
    lines.append(
        "RMSE/MAE in metres on the outputs clamped into [sx_min, sx_max]; 'clamped' counts test"
    )
    lines.append(
        "rows whose raw output was outside it. benchmark-1 is the stage-1 network (B head)."
    )
    return "\n".join(lines)
