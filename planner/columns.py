"""Named views of an (N, 3) scenario array [speed m/s, sx_min m, sx_max m]."""

from __future__ import annotations

import numpy as np


class ScenarioColumns:
    """Mixin for record classes holding scenarios as ``X`` of shape (N, 3)."""

    X: np.ndarray

    def __len__(self) -> int:
        return int(self.X.shape[0])

    @property
    def speed(self) -> np.ndarray:
        """V_s, m/s, shape (N,)."""
        return self.X[:, 0]

    @property
    def sx_min(self) -> np.ndarray:
        """S_x,min, m, shape (N,)."""
        return self.X[:, 1]

    @property
    def sx_max(self) -> np.ndarray:
        """S_x,max, m, shape (N,)."""
        return self.X[:, 2]
