"""Figures and the animation of the physics twin (matplotlib, Agg: no OpenGL needed)."""

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .kinematics import LEGS, Legs, us_to_deg  # noqa: E402
from .plots import _COLOURS, save_gif  # noqa: E402

__all__ = ["gait", "body", "animation"]

_LEG_NAMES = tuple(LEGS)


def _phase_at(summary, t):
    """The gait chosen last before ``t`` ("home" before the first)."""
    gait = "home"
    for ph in summary["phases"]:
        if ph["start_s"] <= t:
            gait = ph["gait"]
    return gait


def _bars(ax, times, stance, row):
    """Stance (dark) and swing (light) of one leg as a bar at ``row``."""
    ax.fill_between(times, row - 0.4, row + 0.4, where=stance, color="0.2", step="post", lw=0)
    ax.fill_between(times, row - 0.4, row + 0.4, where=~stance, color="0.85", step="post",
                    lw=0)


def gait(trace, series, summary, path):
    """Gait diagrams of the settled part of each phase (its last three cycles): from the
    femur widths at the pins (top) and from the twin's foot contacts (bottom)."""
    from ..snn.gaits import pattern
    legs = Legs()
    tick_s = summary["scenario"]["time_scale_factor"] / 1000.0
    phases = summary["phases"]
    phys = summary.get("physics", {}).get("phases", [])
    fig, axes = plt.subplots(2, len(phases), figsize=(3.3 * len(phases) + 1, 5.2),
                             sharey=True, squeeze=False)
    times, grid = series["times"], series["grid_us"]
    ground = trace.on_ground
    drag = ground & trace.swing
    rows = range(len(_LEG_NAMES))
    for col, ph in enumerate(phases):
        period, _ = pattern(ph["gait"])
        a, b = max(ph["start_s"], ph["end_s"] - 3 * period * tick_s), ph["end_s"]
        m = (times >= a) & (times <= b)
        for row, leg in zip(rows, _LEG_NAMES):
            f = LEGS[leg][1]
            lifted = (us_to_deg(grid[m, f]) - legs.home[f]) / legs.lift_span[f] > \
                legs.lift_fraction
            _bars(axes[0, col], times[m], ~lifted, row)
        m = (trace.t >= a) & (trace.t <= b)
        for row, leg in zip(rows, _LEG_NAMES):
            _bars(axes[1, col], trace.t[m], ground[m, row], row)
            if drag[m, row].any():
                axes[1, col].fill_between(trace.t[m], row - 0.4, row + 0.4,
                                          where=drag[m, row], color="tab:red", step="post",
                                          lw=0)
        colour = _COLOURS[ph["gait"]]
        axes[0, col].set_title(f"{col + 1}: {ph['gait']} (seen {ph['seen']})", fontsize=10,
                               color=colour)
        p = phys[col] if col < len(phys) else None
        if p:
            duty = np.mean(list(p["duty_factor"].values()))
            axes[1, col].set_title(f"{p['forward_speed_cm_s']:.1f} cm/s, mean duty {duty:.2f}"
                                   + (", FELL" if p["fell"] else ""), fontsize=9)
        for r in (0, 1):
            ax = axes[r, col]
            ax.set_xlim(a, b)
            ax.set_yticks(list(rows))
            ax.set_yticklabels(list(_LEG_NAMES))
            for k in np.arange(np.ceil(a / tick_s) * tick_s, b, tick_s):
                ax.axvline(k, color="w", lw=0.4)
        axes[1, col].set_xlabel("robot time (s)")
    axes[0, 0].set_ylabel("at the pins\n(femur widths)")
    axes[1, 0].set_ylabel("physics twin\n(foot contacts)")
    fig.suptitle("Gait diagrams, the last three cycles of each phase: stance (at the pins) or "
                 "foot on the ground (twin) dark, swing light"
                 + ("; red: a swing foot on the ground" if drag.any() else "")
                 + "; white lines: network ticks", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def body(trace, summary, path):
    """The body's path seen from above, its roll and pitch, and the speeds per phase
    beside the kinematic model's and the paper's."""
    phys = summary["physics"]["phases"]
    fig = plt.figure(figsize=(12, 6.2))
    gs = fig.add_gridspec(2, 2, width_ratios=(1, 1.5))
    top = fig.add_subplot(gs[:, 0])
    tilt = fig.add_subplot(gs[0, 1])
    bars = fig.add_subplot(gs[1, 1])
    t, pos = trace.t, trace.pos
    top.plot(pos[:, 0], pos[:, 1], color="0.6", lw=0.8)
    for ph in summary["phases"]:
        m = (t >= ph["start_s"]) & (t < ph["end_s"])
        top.plot(pos[m, 0], pos[m, 1], color=_COLOURS[ph["gait"]], lw=2, label=ph["gait"])
    top.plot(pos[0, 0], pos[0, 1], "ko", ms=4)
    top.annotate("start", (pos[0, 0], pos[0, 1]), xytext=(6, -4), textcoords="offset points",
                 fontsize=8)
    handles, labels = top.get_legend_handles_labels()
    seen = dict(zip(labels, handles))
    top.legend(seen.values(), seen.keys(), fontsize=8, loc="upper left")
    top.set_aspect("equal", adjustable="datalim")
    top.set_xlabel("x, to the robot's right at the start (mm)")
    top.set_ylabel("y, ahead at the start (mm)")
    top.set_title("Path of the body's centre, seen from above", fontsize=10)
    top.grid(alpha=0.3)

    _, roll, pitch = trace.tilt_roll_pitch()
    tilt.plot(t, roll, lw=0.7, label="roll (right side up +)")
    tilt.plot(t, pitch, lw=0.7, label="pitch (nose up +)")
    for ph in summary["phases"]:
        tilt.axvspan(ph["start_s"], ph["end_s"], color=_COLOURS[ph["gait"]], alpha=0.08)
    tilt.set_xlabel("robot time (s)")
    tilt.set_ylabel("angle (deg)")
    tilt.legend(fontsize=8, loc="lower left", ncol=2)
    tilt.set_title("Body roll and pitch", fontsize=10)

    names = [f"{i + 1}: {p['gait']}" for i, p in enumerate(phys)]
    x = np.arange(len(phys))
    kin = [ph.get("speed_cm_s") or 0.0 for ph in summary["phases"]][:len(phys)]
    sim = [p["forward_speed_cm_s"] or 0.0 for p in phys]
    b1 = bars.bar(x - 0.2, kin, 0.4, color="0.7", label="kinematic model (pins)")
    b2 = bars.bar(x + 0.2, sim, 0.4, color=[_COLOURS[p["gait"]] for p in phys],
                  label="physics twin (in the colour of its gait)")
    bars.bar_label(b1, fmt="%.1f", fontsize=7)
    bars.bar_label(b2, fmt="%.1f", fontsize=7)
    paper = summary.get("paper_speed_cm_s")
    if paper:
        bars.axhline(paper, color="k", ls="--", lw=0.8, label=f"paper, theoretical ({paper} cm/s)")
    bars.set_xticks(x)
    bars.set_xticklabels(names)
    bars.set_ylabel("forward speed (cm/s)")
    bars.set_ylim(0, max(kin + sim + [paper or 0]) * 1.25)
    bars.legend(fontsize=8, loc="upper left")
    bars.set_title("Forward speed per phase (last three cycles)", fontsize=10)
    fig.suptitle("Physics twin: the body driven by the pulse widths at the pins")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def animation(trace, summary, path, fps=10, max_frames=240):
    """Top and side view of the body per frame (from the twin's poses), as a GIF.

    The views follow the body: their axes are millimetres from the body's centre, and
    the floor's 50 mm grid moves under it. Only the moving parts are redrawn per frame
    (blitting onto one rendered background), so a frame costs a few milliseconds.
    """
    from matplotlib.collections import LineCollection

    from ..snn.balance import _hull
    ft = trace.frame_t
    step = max(1, int(math.ceil(len(ft) / max_frames)))
    idx = list(range(0, len(ft), step))
    ground = trace.on_ground
    k_of = np.clip(np.searchsorted(trace.t, ft) - 1, 0, len(trace.t) - 1)
    pts, box = trace.frame_points, trace.frame_body
    centre = box.mean(axis=1)
    half, grid_mm = 170.0, 50.0

    fig, (top, side) = plt.subplots(1, 2, figsize=(8.6, 4.3), dpi=80,
                                    gridspec_kw={"width_ratios": (1, 1.3)})
    top.set_xlim(-half, half)
    top.set_ylim(-half, half)
    side.set_xlim(-1.1 * half, 1.1 * half)
    side.set_ylim(-12, 110)
    for ax in (top, side):
        ax.set_aspect("equal")
        ax.tick_params(labelsize=7)
    top.set_xlabel("to the right of the body's centre (mm)", fontsize=8)
    top.set_ylabel("ahead of the body's centre (mm)", fontsize=8)
    top.set_title("top view (the heading at the start is up)", fontsize=9)
    side.set_xlabel("ahead of the body's centre (mm)", fontsize=8)
    side.set_ylabel("height over the floor (mm)", fontsize=8)
    side.set_title("side view from the right (the heading at the start is right)", fontsize=9)
    side.axhline(0, color="0.4", lw=1.5)
    side.text(0.02, 0.96, "near legs dark, far legs light; floor marks every 50 mm",
              transform=side.transAxes, fontsize=7, va="top",
              bbox={"facecolor": "white", "edgecolor": "none", "pad": 1})
    top.text(0.02, 0.98, "blue: the head's edge; red: path; floor grid 50 mm",
             transform=top.transAxes, fontsize=7, va="top",
             bbox={"facecolor": "white", "edgecolor": "none", "pad": 1})
    title = fig.text(0.5, 0.975, "", ha="center", va="top", fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.93))

    floor_top = LineCollection([], colors="0.85", linewidths=0.8)
    floor_side = LineCollection([], colors="0.5", linewidths=1.0)
    top.add_collection(floor_top)
    side.add_collection(floor_side)
    trail, = top.plot([], [], "-", color="tab:red", lw=0.8)
    body_top, = top.plot([], [], "-", color="k", lw=1.2)
    head_top, = top.plot([], [], "-", color="tab:blue", lw=3)
    body_side, = side.plot([], [], "-", color="k", lw=1.2)
    legs_top = [top.plot([], [], "-", color="0.3", lw=1.2)[0] for _ in _LEG_NAMES]
    feet_top = [top.plot([], [], "o", ms=6, mec="k")[0] for _ in _LEG_NAMES]
    far = [leg for leg in _LEG_NAMES if leg[1] == "L"]
    order = far + [leg for leg in _LEG_NAMES if leg not in far]
    legs_side = {leg: side.plot([], [], "-", color="0.7" if leg in far else "0.15",
                                lw=1.0 if leg in far else 1.5)[0] for leg in order}
    feet_side = {leg: side.plot([], [], "o", ms=5, mec="k")[0] for leg in order}
    movers = {top: [floor_top, trail, body_top, head_top, *legs_top, *feet_top],
              side: [floor_side, *[a for leg in order for a in (legs_side[leg],
                                                                 feet_side[leg])],
                     body_side]}
    def outline(p):
        h = _hull([tuple(q) for q in p])
        return np.array(h + h[:1])

    def draw(i):
        c = centre[i]
        x0 = np.floor((c[0] - half) / grid_mm) * grid_mm
        y0 = np.floor((c[1] - 1.3 * half) / grid_mm) * grid_mm
        xs = np.arange(x0, c[0] + half + grid_mm, grid_mm) - c[0]
        ys = np.arange(y0, c[1] + 1.3 * half + grid_mm, grid_mm) - c[1]
        floor_top.set_segments([[(x, -half), (x, half)] for x in xs] +
                               [[(-half, y), (half, y)] for y in ys])
        floor_side.set_segments([[(y, 0), (y, -6)] for y in ys])
        upto = trace.t <= ft[i]
        trail.set_data(trace.pos[upto, 0] - c[0], trace.pos[upto, 1] - c[1])
        b = outline(box[i][:, :2] - c[:2])
        body_top.set_data(b[:, 0], b[:, 1])
        # Corners are ordered (x, y, z) = (-+, -+, -+): 3 and 7 are the top front ones.
        head = box[i][[3, 7], :2] - c[:2]
        head_top.set_data(head[:, 0], head[:, 1])
        b = outline(box[i][:, 1:] - [c[1], 0])
        body_side.set_data(b[:, 0], b[:, 1])
        k = k_of[i]
        for n, leg in enumerate(_LEG_NAMES):
            p = pts[i, n] - [c[0], c[1], 0]
            colour = "k" if ground[k, n] else "white"
            legs_top[n].set_data(p[:, 0], p[:, 1])
            feet_top[n].set_data([p[3, 0]], [p[3, 1]])
            feet_top[n].set_markerfacecolor(colour)
            legs_side[leg].set_data(p[:, 1], p[:, 2])
            feet_side[leg].set_data([p[3, 1]], [p[3, 2]])
            feet_side[leg].set_markerfacecolor(colour)
        title.set_text(f"Physics twin   t = {ft[i]:5.2f} s   {_phase_at(summary, ft[i])}   "
                       f"(feet on the ground black, in the air white)")
        return [a for artists in movers.values() for a in artists] + [title]

    save_gif(fig, draw, idx, path, fps, colours=64)
