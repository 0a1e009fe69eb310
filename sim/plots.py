"""Figures and the animation of a co-simulation run (matplotlib, Agg).

Every figure has one time axis, robot seconds (network ticks on a second axis where they
help), titles clear of the data, labelled axes with units and a legend; each is meant to be
read without the README.
"""

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from ..hdl.calibration import JOINT_ORDER  # noqa: E402
from ..snn.balance import _hull  # noqa: E402
from .kinematics import LEGS, Legs, us_to_deg  # noqa: E402

__all__ = ["raster", "gait_diagram", "joint_angles", "animation", "lift_order"]

_COLOURS = {"walk": "tab:blue", "trot": "tab:orange", "run": "tab:green"}
_FW, _BW = "tab:blue", "tab:red"
LEG_NAMES = {"FR": "front right", "MR": "middle right", "BR": "back right",
             "FL": "front left", "ML": "middle left", "BL": "back left"}


def _settled_s(sw):
    """When switch ``sw`` had settled at the pins, robot seconds (None if it did not)."""
    wall = sw.get("settle_ms_wall")
    return None if wall is None else sw["press_s"] + wall / 1e3


def _switches(ax, summary, label_y=0.98):
    """Each switch: its press as a solid line in the new gait's colour, the settle time as
    a band, and a label inside the plot's top edge."""
    for sw in summary["switches"]:
        colour = _COLOURS[sw["to"]]
        ax.axvline(sw["press_s"], color=colour, lw=1.6, zorder=4)
        end = _settled_s(sw)
        text = f"{sw['from']} \u2192 {sw['to']}"
        if end is not None:
            ax.axvspan(sw["press_s"], end, color=colour, alpha=0.15, lw=0, zorder=0)
            text += f"\nsettled in {sw['settle_ms_network']:.1f} ms\n(network time)"
        else:
            text += "\ndid not settle"
        ax.text(sw["press_s"], label_y, " " + text.replace("\n", "\n "),
                transform=ax.get_xaxis_transform(), fontsize=7, va="top", ha="left",
                zorder=5, bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.8,
                                "pad": 1})


def _switch_legend_handles():
    return [Line2D([], [], color="0.3", lw=1.6, label="button press (colour: gait chosen)"),
            Patch(color="0.3", alpha=0.15, label="settling at the pins")]


def raster(raw, summary, path):
    """The network's output spikes against robot time, with the presses and settle times."""
    tick_s = raw["plan"]["tick_s"]
    fig, ax = plt.subplots(figsize=(13, 6.5))
    for lo, colour, kind in ((0, _FW, "FW"), (12, _BW, "BW")):
        xs, ys = [], []
        for k, addrs in raw["outputs"]:
            for a in addrs:
                if lo <= a < lo + 12:
                    xs.append(k * tick_s)
                    ys.append(a)
        ax.scatter(xs, ys, s=14, marker="s", color=colour, zorder=3,
                   label=f"{kind} spike (addresses {lo}..{lo + 11})")
    _switches(ax, summary)
    ax.axhline(11.5, color="0.6", lw=0.6)
    ax.set_yticks(range(24))
    ax.set_yticklabels([f"{a:2d}  {'FW' if a < 12 else 'BW'} {JOINT_ORDER[a % 12]}"
                        for a in range(24)], fontsize=7, family="monospace")
    ax.set_ylim(-0.7, 27.5)                       # room for the switch labels on top
    ax.set_ylabel("output address (action, joint)")
    ax.set_xlabel("robot time (s)")
    top = ax.secondary_xaxis("top", functions=(lambda t: t / tick_s, lambda k: k * tick_s))
    top.set_xlabel(f"network tick (1 ms of network time = {tick_s * 1e3:g} ms of robot "
                   f"time)", fontsize=8)
    handles, _ = ax.get_legend_handles_labels()
    ax.legend(handles=handles + _switch_legend_handles(), fontsize=7, loc="upper right",
              bbox_to_anchor=(1.0, -0.09), ncol=4, frameon=False)
    fig.suptitle("What SpiNNaker sent: the spiking CPG's output spikes, as packets to the "
                 "FPGA", fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _lifted(grid_us, legs):
    """Per leg, a boolean array over frames: the foot is up (femur past the lift point)."""
    out = {}
    for leg, (_, f) in LEGS.items():
        out[leg] = (us_to_deg(grid_us[:, f]) - legs.home[f]) / legs.lift_span[f] > \
            legs.lift_fraction
    return out


def _intervals(times, mask):
    """``[(start, length)]`` of the runs where ``mask`` is true, in robot seconds."""
    if not len(times):
        return []
    dt = times[1] - times[0] if len(times) > 1 else 0.02
    edges = np.diff(np.concatenate(([0], mask.astype(int), [0])))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return [(times[a], (stops_i - a) * dt) for a, stops_i in zip(starts, stops)]


def lift_order(times, lifted, start_s, end_s):
    """The order in which legs lift in the last whole cycle of ``start_s..end_s``: groups of
    legs that lift together, starting with the group of the front right leg, e.g.
    ``[("FR", "ML"), ("BR", "FL"), ("BL", "MR")]``; None if not every leg lifted."""
    onsets = {}
    sel = (times >= start_s) & (times < end_s)
    idx = np.flatnonzero(sel)
    for leg, mask in lifted.items():
        rising = [i for i in idx[1:] if mask[i] and not mask[i - 1]]
        if not rising:
            return None
        onsets[leg] = rising[-1]
    # The last onset of each leg is in the last cycle; group legs lifting in one frame.
    groups = {}
    for leg, i in onsets.items():
        groups.setdefault(i, []).append(leg)
    order = [tuple(sorted(groups[i], key=list(LEGS).index)) for i in sorted(groups)]
    first = next(k for k, g in enumerate(order) if "FR" in g)
    return order[first:] + order[:first]


def gait_diagram(series, summary, path):
    """Stance and swing of every leg against robot time, from the femur widths at the
    pins; each phase's gait as the checker named it, with its lift order."""
    legs = Legs()
    times, grid = series["times"], series["grid_us"]
    lifted = _lifted(grid, legs)
    fig, (strip, ax) = plt.subplots(2, 1, figsize=(13, 5.6), sharex=True,
                                    gridspec_kw={"height_ratios": [2, 5.5], "hspace": 0.05})
    for row, leg in enumerate(LEGS):
        ax.broken_barh(_intervals(times, ~lifted[leg]), (row - 0.35, 0.7), color="0.15",
                       lw=0)
        ax.broken_barh(_intervals(times, lifted[leg]), (row - 0.35, 0.7), facecolor="white",
                       edgecolor="0.15", lw=0.6)
    for ph in summary["phases"]:
        colour = _COLOURS[ph["gait"]]
        strip.axvspan(ph["start_s"], ph["end_s"], color=colour, alpha=0.35, lw=0)
        seen = ph["seen"] or "no gait"
        order = lift_order(times, lifted, ph["start_s"], ph["end_s"])
        order_text = "\n".join("+".join(g) for g in order) if order else "-"
        strip.text((ph["start_s"] + ph["end_s"]) / 2, 0.5,
                   f"{ph['gait']}\n(seen: {seen})\n{order_text}",
                   ha="center", va="center", fontsize=6.5, linespacing=1.1)
    strip.set_yticks([])
    strip.set_ylabel("gait chosen,\ngait seen,\nlegs lifting,\nin order", fontsize=7,
                     rotation=0, ha="right", va="center")
    for sw in summary["switches"]:
        ax.axvline(sw["press_s"], color=_COLOURS[sw["to"]], lw=1.6, zorder=4)
    ax.set_yticks(range(len(LEGS)))
    ax.set_yticklabels([f"{leg} ({LEG_NAMES[leg]})" for leg in LEGS], fontsize=8)
    ax.set_ylim(len(LEGS) - 0.4, -0.6)              # front right on top
    ax.set_xlabel("robot time (s)")
    ax.legend(handles=[Patch(color="0.15", label="stance (foot down)"),
                       Patch(facecolor="white", edgecolor="0.15", label="swing (foot lifted)"),
                       Line2D([], [], color="0.3", lw=1.6,
                              label="button press (colour: gait chosen)")],
              fontsize=7, loc="upper right", bbox_to_anchor=(1.0, -0.16), ncol=3,
              frameon=False)
    fig.suptitle("Gait at the servo pins: when each foot is down or lifted (femur pulse "
                 "widths)", fontsize=11)
    fig.subplots_adjust(left=0.13, right=0.98, top=0.9, bottom=0.2)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def joint_angles(series, summary, path):
    """Small multiples: each leg's coxa and femur angle, and the balance margin."""
    times, angles = series["times"], series["angles"]
    legs = list(LEGS)
    fig, axes = plt.subplots(len(legs) + 1, 1, figsize=(13, 10), sharex=True)
    for ax, leg in zip(axes, legs):
        c, f = LEGS[leg]
        ax.plot(times, angles[:, c], lw=0.9, color="tab:purple")
        ax.plot(times, angles[:, f], lw=0.9, color="tab:brown")
        ax.set_ylabel(f"{LEG_NAMES[leg]}\n(deg)", rotation=0, ha="right", va="center",
                      fontsize=8)
        ax.tick_params(labelsize=7)
        for sw in summary["switches"]:
            ax.axvline(sw["press_s"], color=_COLOURS[sw["to"]], lw=1.0)
    margin = axes[-1]
    margin.plot(times, series["margins"], color="k", lw=0.9)
    margin.axhline(0, color="r", lw=0.8)
    margin.set_ylabel("balance\nmargin\n(mm)", rotation=0, ha="right", va="center",
                      fontsize=8)
    margin.tick_params(labelsize=7)
    margin.set_xlabel("robot time (s)")
    for sw in summary["switches"]:
        margin.axvline(sw["press_s"], color=_COLOURS[sw["to"]], lw=1.0)
    fig.legend(handles=[Line2D([], [], color="tab:purple", label="coxa angle (swings the "
                               "leg along the body)"),
                        Line2D([], [], color="tab:brown", label="femur angle (lifts the leg)"),
                        Line2D([], [], color="k", label="balance margin (centre of mass to "
                               "the support polygon's edge)"),
                        Line2D([], [], color="r", lw=0.8, label="margin 0: tipping"),
                        Line2D([], [], color="0.3", label="button press (colour: gait "
                               "chosen)")],
               loc="lower center", ncol=3, fontsize=7.5, frameon=False)
    fig.suptitle("Modelled SG90 joint angles, from the pulse widths at the servo pins",
                 fontsize=11)
    fig.subplots_adjust(left=0.1, right=0.98, top=0.95, bottom=0.1, hspace=0.15)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def save_gif(fig, draw, frames, path, fps, colours=96):
    """Write the animation ``draw(k)`` for ``k`` in ``frames`` as a GIF, with matplotlib's
    blitting: ``draw`` updates the moving artists for frame ``k`` and returns them; the
    rest of the figure (axes, labels, legend) is rendered once as the background, and
    each frame redraws only those artists. (``FuncAnimation`` with ``PillowWriter`` drew
    the whole figure twice per frame: 13 s of CPU for ``make sim``'s 104 frames, 1.6 s
    this way.) Each frame gets its own palette of ``colours`` (a colour that appears
    only later, a trail say, is never mapped to another)."""
    from PIL import Image
    movers = draw(frames[0])
    for a in movers:
        a.set_animated(True)                   # left out of the background
    fig.canvas.draw()
    background = fig.canvas.copy_from_bbox(fig.bbox)
    images = []
    for k in frames:
        fig.canvas.restore_region(background)
        for a in draw(k):
            (a.axes or fig).draw_artist(a)
        rgb = Image.fromarray(np.asarray(fig.canvas.buffer_rgba())[..., :3])
        images.append(rgb.quantize(colors=colours, method=Image.Quantize.FASTOCTREE,
                                   dither=Image.Dither.NONE))
    plt.close(fig)
    images[0].save(path, save_all=True, append_images=images[1:],
                   duration=round(1000 / fps), loop=0)


def animation(series, summary, path, fps=10, max_frames=240):
    """Top view of the hexapod from the modelled joint angles, as a GIF."""
    legs = Legs()
    g = legs.g
    times, angles = series["times"], series["angles"]
    frame_s = times[1] - times[0] if len(times) > 1 else 0.02
    step = max(1, int(round(1 / fps / frame_s)), int(math.ceil(len(times) / max_frames)))
    idx = list(range(0, len(times), step))
    fig, ax = plt.subplots(figsize=(5, 5.4))
    ax.set_xlim(-150, 150)
    ax.set_ylim(-150, 150)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm), right is the robot's right")
    ax.set_ylabel("y (mm), head up")
    ax.add_patch(plt.Rectangle((-g.body_width / 2, -g.body_depth / 2), g.body_width,
                               g.body_depth, fill=False))
    ax.plot([0], [0], "r+", ms=10, mew=2)
    lines = {leg: ax.plot([], [], "-", color="0.3")[0] for leg in LEGS}
    feet = {leg: ax.plot([], [], "o", ms=7)[0] for leg in LEGS}
    for leg in LEGS:
        hx, hy = g.hip(leg)
        ax.text(hx * 1.6, hy * 1.9 + (8 if hy == 0 else 0), leg, ha="center", va="center",
                fontsize=7, color="0.4")
    poly, = ax.plot([], [], "g-", lw=1.0)
    title = ax.set_title("", fontsize=9)
    ax.legend(handles=[Line2D([], [], marker="o", ls="", color="k", label="foot down"),
                       Line2D([], [], marker="o", ls="", mfc="white", mec="k",
                              label="foot lifted"),
                       Line2D([], [], color="g", label="support polygon"),
                       Line2D([], [], marker="+", ls="", color="r", ms=8, mew=2,
                              label="centre of mass")],
              loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=2, fontsize=7,
              frameon=False)
    fig.subplots_adjust(bottom=0.24, top=0.93)

    def phase_at(t):
        for ph in summary["phases"]:
            if ph["start_s"] <= t < ph["end_s"]:
                return ph["gait"]
        return "home"

    def draw(k):
        a = angles[k]
        ground = []
        for leg in LEGS:
            hx, hy = g.hip(leg)
            fx, fy = legs.foot(a, leg)
            lines[leg].set_data([hx, fx], [hy, fy])
            up = legs.lifted(a, leg)
            feet[leg].set_data([fx], [fy])
            feet[leg].set_markerfacecolor("white" if up else "k")
            feet[leg].set_markeredgecolor("k")
            if not up:
                ground.append((fx, fy))
        if len(ground) >= 3:
            hull = _hull(ground)
            xs, ys = zip(*(hull + hull[:1]))
            poly.set_data(xs, ys)
        else:
            poly.set_data([], [])
        title.set_text(f"top view, robot time {times[k]:5.2f} s: {phase_at(times[k])}")
        return [*lines.values(), *feet.values(), poly, title]

    save_gif(fig, draw, idx, path, fps)
