"""Spike rasters like the paper's figures (matplotlib, Agg): the 24 output addresses
(:func:`raster`), and every population of the network (:func:`network_raster`).

Ref: Gutierrez-Galan et al. 2020, figures "Output spikes for each gait pattern" and
"gait pattern change".
"""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt   # noqa: E402

from .gaits import JOINTS, N_SERVOS, N_ADDRESSES   # noqa: E402

__all__ = ["raster", "network_raster", "POPULATION_ORDER"]

#: Populations from the input to the outputs, as the paper draws the network.
POPULATION_ORDER = ("input", "selector", "stop", "walk", "trot", "run", "output")
_COLOURS = {"input": "black", "selector": "tab:purple", "stop": "tab:gray",
            "walk": "tab:green", "trot": "tab:blue", "run": "tab:red",
            "output": "tab:brown"}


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


def network_raster(path, trains, ticks, title, switches=(), dt=1.0):
    """Write a raster of every population (``{population: [ticks of neuron i]}``, the
    input's spikes included) to ``path`` (PNG): one band per population from input to
    output, its height its size, neuron 0 at the bottom of each band, the gait spikes
    as vertical lines through all bands."""
    names = [n for n in POPULATION_ORDER if n in trains] + \
        [n for n in trains if n not in POPULATION_ORDER]
    sizes = [max(1, len(trains[n])) for n in names]
    fig, axes = plt.subplots(len(names), 1, sharex=True, dpi=110,
                             figsize=(max(7.0, min(18.0, ticks / 14)), 1.2 + 0.075 * sum(sizes)
                                      + 0.25 * len(names)),
                             gridspec_kw={"height_ratios": [s + 2 for s in sizes]})
    for ax, name, size in zip(axes, names, sizes):
        colour = _COLOURS.get(name, "k")
        for i, ts in enumerate(trains[name]):
            ax.scatter([x * dt for x in ts], [i] * len(ts), s=30 if size < 10 else 14,
                       marker="|", linewidths=1.6, color=colour)
        for tick, _ in switches:
            ax.axvline(tick * dt, color="k", lw=0.7, ls="--", zorder=0)
        ax.set_ylim(-0.8, size - 0.2)
        ax.set_ylabel(f"{name}\n({size})", rotation=0, ha="right", va="center", fontsize=8)
        ax.set_yticks([0, size - 1] if size > 1 else [0])
        ax.tick_params(axis="y", labelsize=6)
        ax.grid(axis="x", lw=0.3, alpha=0.5)
        if name == "output":
            ax.axhline(N_SERVOS - 0.5, color="k", lw=0.4, alpha=0.5)
            ax.text(1.002, (N_SERVOS / 2 - 0.5) / size, "FW", transform=ax.transAxes,
                    fontsize=7, va="center")
            ax.text(1.002, (N_SERVOS * 1.5 - 0.5) / size, "BW", transform=ax.transAxes,
                    fontsize=7, va="center")
    top = axes[0]
    for tick, gait in switches:
        top.text(tick * dt, 1.02, f" {gait}", transform=top.get_xaxis_transform(),
                 fontsize=8, va="bottom")
    axes[-1].set_xlim(0, ticks * dt)
    axes[-1].set_xlabel("network time (ms; one tick = 1 ms)")
    fig.suptitle(title, fontsize=10)
    fig.supylabel("neuron index within each population", fontsize=8)
    fig.tight_layout(h_pad=0.3)
    fig.savefig(path)
    plt.close(fig)
    return path
