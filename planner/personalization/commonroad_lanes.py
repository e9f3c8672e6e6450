"""Lane coordinates from a CommonRoad lanelet network, for :mod:`planner.personalization.commonroad`.

A vehicle's lateral position is measured against the lane it is in, not against one reference
line of the road: each step is assigned a lanelet, the signed offset from that lanelet's centre
line is taken (positive to the left), and the offsets are chained into one continuous lateral
coordinate by adding, at each change of lanelet, the distance between the old and the new
centre line at the vehicle's position. A lane that bends or converges (an on-ramp joining the
main lanes) then moves its vehicles with it instead of showing as lateral motion.

Pure numpy on arrays read from the network: :class:`LaneGeometry` holds what
:mod:`~planner.personalization.commonroad` needs of it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["LaneGeometry", "Projection", "project", "CHAIN_REACH"]

CHAIN_REACH = 400.0
"""How far (m) a lanelet's extended centre line follows successors and predecessors, so that
offsets near a lanelet's ends, and the surrounding vehicles' positions (the gap-acceptance
model looks up to 250 m ahead), are measured along the lane rather than off its end."""

# Transition kinds between the lanelets of two consecutive steps.
SAME, ALONG, LEFT, RIGHT, JUMP = "same", "along", "left", "right", "jump"


@dataclass(frozen=True)
class Projection:
    """Points projected onto a polyline (all shapes (n,)): signed offset (m, positive to the
    left of the direction of travel), arclength of the foot point (m, from the polyline's start),
    unit tangent (n, 2) there, and whether the foot lies strictly inside the polyline (not
    clamped to one of its ends)."""

    offset: np.ndarray
    arclength: np.ndarray
    tangent: np.ndarray
    inside: np.ndarray


def project(line: np.ndarray, points: np.ndarray) -> Projection:
    """Project ``points`` (n, 2) onto the polyline ``line`` (m, 2), m ≥ 2, by nearest segment."""
    a, b = line[:-1], line[1:]
    ab = b - a
    seg_len = np.sqrt((ab**2).sum(axis=1))
    keep = seg_len > 1e-9  # repeated vertices: no direction
    a, ab, seg_len = a[keep], ab[keep], seg_len[keep]
    cum = np.concatenate([[0.0], np.cumsum(seg_len)])
    rel = points[:, None, :] - a[None, :, :]
    t = np.clip((rel * ab[None]).sum(axis=-1) / (seg_len**2)[None], 0.0, 1.0)
    foot = a[None] + t[..., None] * ab[None]
    d2 = ((points[:, None, :] - foot) ** 2).sum(axis=-1)
    k = d2.argmin(axis=1)
    rows = np.arange(len(points))
    tk = t[rows, k]
    cross = ab[k, 0] * rel[rows, k, 1] - ab[k, 1] * rel[rows, k, 0]
    dist = np.sqrt(d2[rows, k])
    offset = np.where(cross >= 0, dist, -dist)
    inside = ~(((k == 0) & (tk <= 0.0)) | ((k == len(ab) - 1) & (tk >= 1.0)))
    return Projection(
        offset=offset,
        arclength=cum[k] + tk * seg_len[k],
        tangent=ab[k] / seg_len[k, None],
        inside=inside,
    )


def _join(parts: list[np.ndarray]) -> np.ndarray:
    """Concatenate polylines that share their joint vertices (dropping repeated joints)."""
    out = [parts[0]]
    for p in parts[1:]:
        start = 1 if np.allclose(out[-1][-1], p[0], atol=1e-6) else 0
        out.append(p[start:])
    return np.concatenate(out)


class LaneGeometry:
    """What the extraction needs of a lanelet network: centre lines, adjacency, chains.

    Args:
        centres: lanelet id → centre vertices (m, 2), in the direction of travel.
        successors, predecessors: lanelet id → ids.
        left, right: lanelet id → the adjacent lanelet id in the same direction, or None.
    """

    def __init__(
        self,
        centres: dict[int, np.ndarray],
        successors: dict[int, list[int]],
        predecessors: dict[int, list[int]],
        left: dict[int, int | None],
        right: dict[int, int | None],
    ) -> None:
        self.centres = centres
        self.successors = successors
        self.predecessors = predecessors
        self.left = left
        self.right = right
        self._chains: dict[int, tuple[np.ndarray, float]] = {}

    @classmethod
    def from_network(cls, network: object) -> LaneGeometry:
        """From a ``commonroad.scenario.lanelet.LaneletNetwork``; adjacency in the opposite
        direction is ignored (a lane change is into a lane of the same direction)."""
        centres, succ, pred, left, right = {}, {}, {}, {}, {}
        for ll in network.lanelets:  # type: ignore[attr-defined]
            i = int(ll.lanelet_id)
            centres[i] = np.asarray(ll.center_vertices, dtype=np.float64)
            succ[i] = [int(s) for s in ll.successor]
            pred[i] = [int(p) for p in ll.predecessor]
            left[i] = (
                int(ll.adj_left) if ll.adj_left is not None and ll.adj_left_same_direction else None
            )
            right[i] = (
                int(ll.adj_right)
                if ll.adj_right is not None and ll.adj_right_same_direction
                else None
            )
        return cls(centres, succ, pred, left, right)

    def lane_count(self) -> int:
        """The most lanelets side by side (1 means no lane change is possible anywhere)."""
        best = 0
        for i in self.centres:
            if self.left.get(i) is None:  # the leftmost of a cross-section: walk right
                n, j, seen = 1, self.right.get(i), {i}
                while j is not None and j not in seen:
                    seen.add(j)
                    n += 1
                    j = self.right.get(j)
                best = max(best, n)
        return best

    def chain(self, lanelet: int) -> tuple[np.ndarray, float]:
        """The lanelet's centre line extended by first successors and first predecessors up to
        :data:`CHAIN_REACH` each way, and the arclength (m) at which the lanelet itself starts."""
        if lanelet in self._chains:
            return self._chains[lanelet]
        own = self.centres[lanelet]
        before: list[np.ndarray] = []
        reach, j, seen = 0.0, lanelet, {lanelet}
        while reach < CHAIN_REACH and self.predecessors.get(j):
            j = self.predecessors[j][0]
            if j in seen:
                break
            seen.add(j)
            before.insert(0, self.centres[j])
            reach += _length(self.centres[j])
        after: list[np.ndarray] = []
        reach, j = 0.0, lanelet
        while reach < CHAIN_REACH and self.successors.get(j):
            j = self.successors[j][0]
            if j in seen:
                break
            seen.add(j)
            after.append(self.centres[j])
            reach += _length(self.centres[j])
        line = _join([*before, own, *after])
        start = _length(_join(before)) if before else 0.0
        self._chains[lanelet] = (line, start)
        return line, start

    def transition(self, a: int, b: int) -> str:
        """How a vehicle went from lanelet ``a`` to ``b`` between two steps: :data:`SAME`,
        :data:`ALONG` (successor or predecessor), :data:`LEFT` / :data:`RIGHT` (into the adjacent
        lane of the same direction, also across lanelet joints) or :data:`JUMP` (unrelated)."""
        if a == b:
            return SAME
        near_a = {a, *self.successors.get(a, []), *self.predecessors.get(a, [])}
        if b in near_a:
            return ALONG
        near_b = {b, *self.successors.get(b, []), *self.predecessors.get(b, [])}
        if any(self.left.get(x) in near_b for x in near_a):
            return LEFT
        if any(self.right.get(x) in near_b for x in near_a):
            return RIGHT
        return JUMP


def _length(line: np.ndarray) -> float:
    return float(np.sqrt((np.diff(line, axis=0) ** 2).sum(axis=1)).sum())
