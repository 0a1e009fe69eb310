"""Static balance of the hexapod, tick by tick, from the servo commands (FW/BW events).

Ref: docs/spec.md §7 (body 89 mm wide x 90 mm deep, coxa and femur joints only);
docs/spec.md §3 (each servo holds the last width it was told: FW, BW, or home after reset).

The paper gives the body but not the legs, so the leg geometry is ours (the README lists
it): six hips on the body's long edges, front/middle/back, a foot ``reach`` mm out from
its hip, front and back legs splayed by ``splay`` degrees, and a coxa that turns the
foot ``swing`` degrees forward (FW) or backward (BW) about its home angle.

Stance rule, from the femur commands: a femur told FW lifts its foot; told BW (or at
home) the foot is down -- but a servo is not instant, so a leg counts as lifted from the
tick of its femur's FW until ``lower_ticks`` ticks after the femur was last FW (default 1:
the tick the BW arrives). Feet on the ground are where their coxa points; in a tick in
which a coxa moves, both its old and its new position are checked.

Statically stable = the centre of mass (the body's centre) lies inside the convex hull
of the feet on the ground; the margin is its distance to the nearest edge of that hull
(negative outside, -inf with no foot down).
"""

import math
from dataclasses import dataclass

import numpy as np

from .gaits import LEGS, N_SERVOS, _spike_map

__all__ = ["Geometry", "support_margin", "Track", "track"]

_ROWS = {"F": 1, "M": 0, "B": -1}


@dataclass(frozen=True)
class Geometry:
    """Leg geometry, in mm and degrees; x to the right, y forward, origin at the body
    centre (also the centre of mass)."""

    body_width: float = 89.0
    body_depth: float = 90.0
    reach: float = 70.0
    splay: float = 30.0
    swing: float = 15.0
    lower_ticks: int = 1

    def __post_init__(self):
        for name in ("body_width", "body_depth", "reach"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0 mm, got {getattr(self, name)!r}")
        if not 0 <= self.lower_ticks:
            raise ValueError(f"lower_ticks must be >= 0, got {self.lower_ticks!r}")

    def hip(self, leg):
        """(x, y) of a leg's hip, e.g. ``hip("FR")``."""
        row, side = leg[0], leg[1]
        return ((self.body_width / 2) * (1 if side == "R" else -1),
                (self.body_depth / 2) * _ROWS[row])

    def foot(self, leg, coxa="home"):
        """(x, y) of a leg's foot with its coxa at ``"home"``, ``"FW"`` or ``"BW"``."""
        theta = self.splay * _ROWS[leg[0]] + \
            {"home": 0.0, "FW": self.swing, "BW": -self.swing}[coxa]
        x, y = self.hip(leg)
        c, s = math.cos(math.radians(theta)), math.sin(math.radians(theta))
        return (x + self.reach * c, y + self.reach * s) if leg[1] == "R" else \
            (x - self.reach * c, y + self.reach * s)


def _hull(points):
    pts = sorted(set(points))
    if len(pts) <= 2:
        return pts

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return lower[:-1] + upper[:-1]          # counter-clockwise


def _seg_dist(p, a, b):
    ax, ay, bx, by = a[0], a[1], b[0], b[1]
    dx, dy = bx - ax, by - ay
    L = dx * dx + dy * dy
    t = 0.0 if L == 0 else max(0.0, min(1.0, ((p[0] - ax) * dx + (p[1] - ay) * dy) / L))
    return math.hypot(p[0] - ax - t * dx, p[1] - ay - t * dy)


def support_margin(feet, com=(0.0, 0.0)):
    """Signed distance (mm) from ``com`` to the edge of the convex hull of ``feet``:
    positive inside (statically stable), negative outside, -inf for no feet."""
    hull = _hull([tuple(map(float, f)) for f in feet])
    if not hull:
        return -math.inf
    if len(hull) < 3:
        a, b = hull[0], hull[-1]
        return -_seg_dist(com, a, b)
    n = len(hull)
    inside = True
    for k in range(n):
        a, b = hull[k], hull[(k + 1) % n]
        if (b[0] - a[0]) * (com[1] - a[1]) - (b[1] - a[1]) * (com[0] - a[0]) < 0:
            inside = False
    d = min(_seg_dist(com, hull[k], hull[(k + 1) % n]) for k in range(n))
    return d if inside else -d


@dataclass
class Track:
    """Balance of a run, per tick.

    Members
    -------
    margin : numpy.ndarray
        Support margin (mm) of each tick (the smaller of the coxa positions checked).
    lifted : list of tuple
        Legs off the ground in each tick.
    """

    margin: np.ndarray
    lifted: list

    @property
    def min_margin(self):
        return float(self.margin.min()) if len(self.margin) else math.inf

    @property
    def worst_tick(self):
        return int(self.margin.argmin()) if len(self.margin) else None

    @property
    def stable(self):
        return self.min_margin > 0


def track(spikes, ticks, geometry=Geometry()):
    """The :class:`Track` of ``ticks`` ticks of output, a map ``address -> ticks``.

    Servos start at home (docs/spec.md §3: home is the position after reset).
    """
    by_tick = [[] for _ in range(ticks)]
    for a, ts in _spike_map(spikes).items():
        for t in ts:
            if 0 <= t < ticks:
                by_tick[t].append(a)
    state = ["home"] * N_SERVOS
    last_up = {leg: None for leg in LEGS}       # last tick its femur was FW
    margins = np.empty(ticks)
    lifted_all = []
    feet_cache = {}

    def feet(legs, coxa):
        key = (legs, coxa)
        if key not in feet_cache:
            feet_cache[key] = support_margin(
                [geometry.foot(leg, c) for leg, c in zip(legs, coxa)])
        return feet_cache[key]

    for t in range(ticks):
        before = list(state)
        for a in sorted(by_tick[t]):
            state[a % N_SERVOS] = "BW" if a >= N_SERVOS else "FW"
        for leg, (c, f) in LEGS.items():
            if state[f] == "FW":
                last_up[leg] = t
        lifted = tuple(leg for leg in LEGS
                       if last_up[leg] is not None and t - last_up[leg] <= geometry.lower_ticks)
        down = tuple(leg for leg in LEGS if leg not in lifted)
        m = min(feet(down, tuple(s[LEGS[leg][0]] for leg in down)) for s in (before, state))
        margins[t] = m
        lifted_all.append(lifted)
    return Track(margins, lifted_all)
