"""The project's one comparison metric: cross-track deviation between two paths.

Definition
----------
For a point P (A, B, C or D), the cross-track deviation of trajectory ``a`` from a
reference ``b`` is, for each sample of a's path of P, the distance to b's path of P taken as
a polyline. A sample counts only where its foot point (closest point) lies inside b's path,
not past either end. The figures reported are the max and the RMS of the larger of the two
directions (a to b and b to a), so the metric is symmetric.

The foot point is searched only within an along-track window of +-:data:`WINDOW` (2 m)
around the sample's own along-track position: the arc length of a's path of P from its
start, measured from its points. A circle driven twice or the legs of a U-turn (2 m apart
or more) then never match the wrong lap or leg, however near they lie. Both paths start from
the same pose, as every run of this project does. The window covers the largest gap seen
between a sample's own position and its foot point's on b, 0.28 m (point A at 8 m/s,
linear against physics), and the largest along-track lag, 0.90 m (the linear model), and it
keeps apart path parts 3 m or more apart along the track (half a U-turn of 1 m radius).

The along-track lag of a behind b is, for each sample of a at time t, how far b's own
position at the same t lies ahead of a's foot point, both measured along b's path in s:
``lag = s_b(t) - s_b(foot of a(t))``. A time-delayed copy on the same path has zero
cross-track deviation and a lag of delay times V.

This module imports only ``kinematic``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from kinematic.errors import InputError
from kinematic.trajectory import Trajectory

__all__ = [
    "AXLES",
    "WINDOW",
    "CrossTrack",
    "channel_difference",
    "cross_track",
    "cross_track_profile",
    "deviation_profile",
    "deviation_samples",
    "overshoot",
    "peak_abs",
    "peak_slip_deg",
    "settling_distance",
]

#: The axles of the rigid body's slip diagnostics, ``slip_<axle>`` in ``Trajectory.extra``.
AXLES = ("front", "rear", "trailer")

_END_TOL = 1e-9  # slack on the segment parameter at the ends of the reference path
_K_NEAREST = 4  # nearest vertices; the foot lies on a segment next to one of them
#: Along-track half-width of the foot point search, m (module docstring).
WINDOW = 2.0
_K_MORE = (16, 64)  # nearest vertices asked for when none of the first lies in the window


@dataclass(frozen=True)
class CrossTrack:
    """Cross-track deviation of one point between two trajectories.

    Attributes
    ----------
    point : str
    max : float
        Max cross-track deviation, m (larger of the two directions).
    rms : float
        RMS cross-track deviation, m (larger of the two directions).
    s_at_max : float
        s (of the trajectory whose sample gave the max) where the max occurs, m.
    lag_max : float
        Largest |along-track lag| of a behind b, m (0 if times do not overlap).
    lag_end : float
        Along-track lag at a's last sample that has a foot point, m.
    counted : float
        Fraction of a's samples whose foot point lies inside b's path.
    """

    point: str
    max: float
    rms: float
    s_at_max: float
    lag_max: float
    lag_end: float
    counted: float

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def _arc_length(xy: np.ndarray) -> np.ndarray:
    """Arc length of a path at each of its points, from its first, m."""
    return np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])


def _candidates(p: np.ndarray, ref: np.ndarray, tree: cKDTree, k: int):
    """Segments next to the k vertices of ``ref`` nearest each row of ``p``, and the
    projections on them: (cand, u, uc, dist), each (n, 2k).

    Worked on x and y apart: the same operations in the same order as on the stacked
    pairs, so the same bits (checked on the default comparisons at 0.22 and 4 m/s, every
    engine, A, B and D, both ways), in 0.77-0.84 of the metric's time on a per-step run."""
    m = len(ref)
    k = min(k, m)
    _, idx = tree.query(p, k=k)
    idx = np.asarray(idx).reshape(len(p), k)
    cand = np.clip(np.concatenate([idx - 1, idx], axis=1), 0, m - 2)
    rx, ry = ref[:, 0], ref[:, 1]
    x0, y0 = rx[cand], ry[cand]
    dx, dy = rx[cand + 1] - x0, ry[cand + 1] - y0
    relx, rely = p[:, :1] - x0, p[:, 1:2] - y0
    u = (relx * dx + rely * dy) / (dx * dx + dy * dy)
    uc = np.clip(u, 0.0, 1.0)
    fx, fy = p[:, :1] - (x0 + uc * dx), p[:, 1:2] - (y0 + uc * dy)  # from the foot to p
    dist = np.sqrt(fx * fx + fy * fy)
    return cand, u, uc, dist


def _outside_window(cand, s_p, s_ref, window: float) -> np.ndarray:
    """True where a candidate segment lies wholly outside s_p +- window."""
    return (s_ref[cand + 1] < s_p[:, None] - window) | (s_ref[cand] > s_p[:, None] + window)


def _foot_points(
    p: np.ndarray,
    ref: np.ndarray,
    s_p: np.ndarray | None = None,
    s_ref: np.ndarray | None = None,
    window: float | None = None,
):
    """Distance from each row of ``p`` to polyline ``ref``, its segment and parameter.

    With ``s_p``, ``s_ref`` (the along-track positions of p's rows and of ref's vertices)
    and ``window``, only segments within ``s_p +- window`` count.

    Returns (dist, seg, u_clamped, inside), where inside is False where the foot point
    falls past either end of ``ref``; there dist, seg and u_clamped are no foot point's.
    """
    m = len(ref)
    if m < 2:
        raise InputError("reference path: needs at least two distinct points")
    tree = cKDTree(ref)
    cand, u, uc, dist = _candidates(p, ref, tree, _K_NEAREST)
    if window is not None:
        dist = np.where(_outside_window(cand, s_p, s_ref, window), np.inf, dist)
        # A row whose whole window lies past the end of ref (a run that ended early,
        # against a longer one) has no segment in it, so no search can find one: its foot
        # point is past the end, as the last loop below would find, without the searches.
        past = s_p - window > s_ref[-1]
        cand[past, 0], u[past, 0] = m - 2, 2.0
        for k in _K_MORE:  # no near vertex in the window: ask for more
            missing = np.nonzero(np.isinf(dist).all(axis=1) & ~past)[0]
            if len(missing) == 0 or k >= 2 * m:
                break
            c2, u2, uc2, d2 = _candidates(p[missing], ref, tree, k)
            d2 = np.where(_outside_window(c2, s_p[missing], s_ref, window), np.inf, d2)
            best2 = np.argmin(d2, axis=1)
            r2 = np.arange(len(missing))
            # Keep the width of the arrays: the found candidate goes to column 0.
            cand[missing, 0] = c2[r2, best2]
            u[missing, 0], uc[missing, 0] = u2[r2, best2], uc2[r2, best2]
            dist[missing, 0] = d2[r2, best2]
        for i in np.nonzero(np.isinf(dist).all(axis=1) & ~past)[0]:  # each segment in the window
            j0 = max(0, int(np.searchsorted(s_ref, s_p[i] - window)) - 1)
            j1 = min(m - 2, int(np.searchsorted(s_ref, s_p[i] + window)))
            if j1 < j0:  # the window lies past an end of ref: no foot point
                cand[i, 0], u[i, 0] = (0, -1.0) if s_p[i] < s_ref[0] else (m - 2, 2.0)
                continue
            c, ui, uci, di = _project(p[i], ref, np.arange(j0, j1 + 1))
            b = int(np.argmin(di))
            cand[i, 0], u[i, 0], uc[i, 0], dist[i, 0] = c[b], ui[b], uci[b], di[b]
    best = np.argmin(dist, axis=1)
    rows = np.arange(len(p))
    seg = cand[rows, best]
    u_best = u[rows, best]
    inside = ~(((seg == 0) & (u_best < -_END_TOL)) | ((seg == m - 2) & (u_best > 1 + _END_TOL)))
    return dist[rows, best], seg, uc[rows, best], inside


def _project(q: np.ndarray, ref: np.ndarray, segs: np.ndarray):
    """Projection of one point on the segments ``segs`` of ``ref``: (segs, u, uc, dist)."""
    p0 = ref[segs]
    d = ref[segs + 1] - p0
    u = ((q - p0) * d).sum(axis=1) / (d * d).sum(axis=1)
    uc = np.clip(u, 0.0, 1.0)
    return segs, u, uc, np.hypot(*(q - p0 - uc[:, None] * d).T)


def _distinct(xy: np.ndarray, *cols: np.ndarray):
    """Drop samples that repeat the previous position (zero-length segments)."""
    keep = np.ones(len(xy), dtype=bool)
    keep[1:] = np.hypot(*(np.diff(xy, axis=0).T)) > 1e-12
    return (xy[keep], *(c[keep] for c in cols))


def _one_way(a: Trajectory, b: Trajectory, point: str):
    pa = a.xy(point)
    pb, sb, tb = _distinct(b.xy(point), b["s"], b["t"])
    dist, seg, uc, inside = _foot_points(pa, pb, _arc_length(pa), _arc_length(pb), WINDOW)
    s_foot = sb[seg] + uc * (sb[seg + 1] - sb[seg])
    return dist, s_foot, inside, (sb, tb)


def deviation_samples(a: Trajectory, b: Trajectory, point: str) -> tuple[np.ndarray, np.ndarray]:
    """Per sample of a: whether it counts (its foot point inside b's path) and its distance
    to b's path of ``point``, m (the a to b direction of :func:`cross_track`), for a report
    that groups a's samples by another channel of theirs."""
    dist, _, inside, _ = _one_way(a, b, point)
    return inside, dist


def deviation_profile(a: Trajectory, b: Trajectory, point: str) -> tuple[np.ndarray, np.ndarray]:
    """Per-sample cross-track deviation of a from b (a to b direction), counted samples only.

    Returns
    -------
    s, d : ndarray
        a's s and the distance to b's path, m, for samples whose foot point is inside.
    """
    dist, _, inside, _ = _one_way(a, b, point)
    return a["s"][inside], dist[inside]


def cross_track(a: Trajectory, b: Trajectory, point: str) -> CrossTrack:
    """Cross-track deviation and along-track lag of trajectory ``a`` against ``b``.

    See the module docstring for the definition.
    """
    return cross_track_profile(a, b, point)[0]


def cross_track_profile(
    a: Trajectory, b: Trajectory, point: str
) -> tuple[CrossTrack, tuple[np.ndarray, np.ndarray]]:
    """:func:`cross_track` and, from the same foot points, :func:`deviation_profile`."""
    best = None
    profile = None
    for first, second in ((a, b), (b, a)):
        dist, s_foot, inside, ref = _one_way(first, second, point)
        if first is a:
            forward = (s_foot, inside, ref)
            profile = (a["s"][inside], dist[inside])
        if not inside.any():
            continue
        d = dist[inside]
        i = int(np.argmax(d))
        row = (float(d[i]), math.sqrt(float(np.mean(d**2))), float(first["s"][inside][i]))
        if best is None:
            best = [row[0], row[1], row[2]]
        else:
            if row[0] > best[0]:
                best[0], best[2] = row[0], row[2]
            best[1] = max(best[1], row[1])
    if best is None:
        raise InputError(f"point {point}: the two paths do not overlap anywhere")

    # Along-track lag of a behind b, at equal times, measured along b's path.
    s_foot, inside, (sb, tb) = forward
    ta = a["t"]
    lo, hi = (tb[0], tb[-1]) if tb[0] <= tb[-1] else (tb[-1], tb[0])
    timed = inside & (ta >= lo) & (ta <= hi)
    order = np.argsort(tb)
    if timed.any():
        s_b_at_t = np.interp(ta[timed], tb[order], sb[order])
        lag = (s_b_at_t - s_foot[timed]) * np.sign(sb[-1] - sb[0] or 1.0)
        lag_max, lag_end = float(np.max(np.abs(lag))), float(lag[-1])
    else:
        lag_max = lag_end = 0.0
    ct = CrossTrack(point, best[0], best[1], best[2], lag_max, lag_end, float(inside.mean()))
    return ct, profile


def channel_difference(a: Trajectory, b: Trajectory, channel: str) -> float:
    """Max |a.channel - b.channel| at equal s, over the s range both cover (rad or m)."""
    sa, sb = a["s"], b["s"]
    sgn = 1.0 if (sb[-1] - sb[0]) >= 0 else -1.0
    order = np.argsort(sgn * sb)
    # No sorting here: lo > hi means the ranges do not overlap (sel is then empty);
    # sorting them used to turn disjoint ranges into a spurious overlap.
    lo = max(sgn * sa[0], sgn * sb[0])
    hi = min(sgn * sa[-1], sgn * sb[-1])
    sel = (sgn * sa >= lo) & (sgn * sa <= hi)
    if not sel.any():
        return 0.0
    bv = np.interp(sgn * sa[sel], sgn * sb[order], b[channel][order])
    return float(np.max(np.abs(a[channel][sel] - bv)))


def overshoot(traj: Trajectory, target: float) -> float:
    """How far y_B goes past the target H (in H's direction), m; 0 if it never does."""
    sgn = 1.0 if target >= 0 else -1.0
    return max(0.0, float(np.max(sgn * (traj["y_B"] - target))))


def settling_distance(traj: Trajectory, target: float, band: float = 0.01) -> float | None:
    """|s| after which |y_B - H| stays within ``band * |H|``; None if it never settles."""
    err = np.abs(traj["y_B"] - target)
    tol = band * abs(target) if target != 0 else band
    outside = np.nonzero(err > tol)[0]
    if len(outside) == 0:
        return 0.0
    last = outside[-1]
    if last == len(err) - 1:
        return None
    return float(abs(traj["s"][last + 1]))


def peak_abs(traj: Trajectory, name: str, scale: float = 1.0) -> float:
    """Largest |value| of the diagnostic ``traj.extra[name]``, times ``scale``.

    NaN if the run has no such channel (the kinematic models have none) or no samples.
    """
    if name not in traj.extra or len(traj) == 0:
        return math.nan
    return float(np.max(np.abs(traj.extra[name]))) * scale


def peak_slip_deg(traj: Trajectory) -> dict[str, float]:
    """Peak |slip angle| of each axle (:data:`AXLES`) over the run, deg; NaN if not recorded."""
    return {k: peak_abs(traj, f"slip_{k}", 180.0 / math.pi) for k in AXLES}
