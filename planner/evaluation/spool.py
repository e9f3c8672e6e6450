"""The shards' outputs on disk until they are merged into the study's records.

Shards arrive in any order (:mod:`planner.evaluation.executors`); :class:`ShardSpool` writes
each under its own number and reads them back in shard order, so the merge is the same whichever
executor ran them.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from planner.evaluation.shards import ShardOutput, csv_columns, parquet_schema, summary_columns

__all__ = ["ShardSpool"]


class ShardSpool:
    """The shards' outputs in ``directory`` (inside the result's temporary directory), until
    merged. The summary columns of one policy are in memory at a time
    (:data:`planner.evaluation.resources.BYTES_PER_EPISODE`). ``tracking``: the shards carry
    the tracking columns (:func:`~planner.evaluation.shards.csv_columns`).
    """

    def __init__(
        self, directory: Path, n_shards: int, n_policies: int, tracking: bool = False
    ) -> None:
        self.dir = directory
        self.dir.mkdir()
        self.n_shards, self.n_policies, self.tracking = n_shards, n_policies, tracking
        self.seconds: dict[int, float] = {}

    def _name(self, k: int, suffix: str) -> Path:
        return self.dir / f"{k:06d}.{suffix}"

    def add(self, out: ShardOutput) -> None:
        """Write one shard's scenarios, summary columns and per-policy records."""
        self._name(out.index, "X.npy").write_bytes(out.scenarios)
        self._name(out.index, "npz").write_bytes(out.columns)
        for j, rows in enumerate(out.rows):
            self._name(out.index, f"p{j:03d}.rows").write_bytes(rows)
        self.seconds[out.index] = out.seconds

    def columns(self, j: int) -> dict[str, np.ndarray]:
        """Policy ``j``'s summary columns over every shard (each shard's file opened once)."""
        names = summary_columns(self.tracking)
        parts: dict[str, list[np.ndarray]] = {name: [] for name in names}
        for k in range(self.n_shards):
            with np.load(self._name(k, "npz"), allow_pickle=False) as z:
                for name in names:
                    parts[name].append(z[f"{j}/{name}"])
        return {name: np.concatenate(p) for name, p in parts.items()}

    def scenario(self, c: int) -> np.ndarray:
        """Column ``c`` of the scenarios (0: V_s, 1: S_x,min, 2: S_x,max) over every shard."""
        return np.concatenate(
            [
                np.load(self._name(k, "X.npy"), mmap_mode="r", allow_pickle=False)[:, c]
                for k in range(self.n_shards)
            ]
        )

    def write_csv(self, path: Path) -> None:
        """``episodes.csv``: the header, then each policy's rows, shard after shard."""
        with open(path, "wb") as dst:
            dst.write((",".join(csv_columns(self.tracking)) + "\n").encode())
            for j in range(self.n_policies):
                for k in range(self.n_shards):
                    with open(self._name(k, f"p{j:03d}.rows"), "rb") as src:
                        shutil.copyfileobj(src, dst, 1 << 20)

    def write_parquet(self, path: Path) -> None:
        """``episodes.parquet``: each policy's shards as row groups, in the CSV's order."""
        import pyarrow.parquet as pq

        with pq.ParquetWriter(path, parquet_schema(self.tracking), compression="zstd") as writer:
            for j in range(self.n_policies):
                for k in range(self.n_shards):
                    writer.write_table(pq.read_table(self._name(k, f"p{j:03d}.rows")))

    def remove(self) -> None:
        """Delete the spooled files (once merged)."""
        shutil.rmtree(self.dir)
