"""Spike rasters of the 24 output addresses, like the paper's figures (matplotlib, Agg).

Ref: Gutierrez-Galan et al. 2020, figures "Output spikes for each gait pattern" and
"gait pattern change".
"""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt   # noqa: E402

from .gaits import JOINTS, N_SERVOS, N_ADDRESSES   # noqa: E402

__all__ = ["raster"]


def raster(path, spikes, ticks, title, switches=(), settles=(), dt=1.0):
    """Write a raster of ``spikes`` (``{address: ticks}``) to ``path`` (PNG).

    ``switches`` are ``(tick, gait)`` gait spikes, drawn as vertical lines; ``settles``
    are ``(tick, settle_ticks)``: the interval from a gait spike until the output is the
    new gait's stable pattern, shaded and labelled.
    """
    fig, ax = plt.subplots(figsize=(max(6.0, min(18.0, ticks / 14)), 5.2), dpi=110)
    for a in range(N_ADDRESSES):
        ts = [t * dt for t in spikes.get(a, ())]
        colour = "tab:blue" if a < N_SERVOS else "tab:orange"
        ax.scatter(ts, [a] * len(ts), s=40, marker="|", linewidths=2.0, color=colour)
    for t, gait in switches:
        ax.axvline(t * dt, color="k", lw=0.8, ls="--")
        ax.text(t * dt, N_ADDRESSES + 0.3, f" {gait}", fontsize=8, va="bottom")
    for t, s in settles:
        if s is None:
            continue
        ax.axvspan(t * dt, (t + s) * dt, color="tab:red", alpha=0.15, lw=0)
        ax.text((t + s / 2) * dt, -1.6, f"{s * dt:g} ms", fontsize=7, ha="center",
                va="top", color="tab:red")
    labels = [f"{a} {JOINTS[a % N_SERVOS]} {'BW' if a >= N_SERVOS else 'FW'}"
              for a in range(N_ADDRESSES)]
    ax.set_yticks(range(N_ADDRESSES))
    ax.set_yticklabels(labels, fontsize=6)
    ax.set_ylim(-2.5, N_ADDRESSES + 1.5)
    ax.set_xlim(0, ticks * dt)
    ax.set_xlabel("network time (ms)")
    ax.set_ylabel("output address")
    ax.set_title(title, fontsize=10)
    ax.grid(axis="x", lw=0.3, alpha=0.5)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
