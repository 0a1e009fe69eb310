"""Build the top and run the co-simulation (the cocotb side is :mod:`npod.sim.cosim`)."""

import json
from pathlib import Path

from .. import paths
from ..flow.verilator import Simulation
from ..hdl.calibration import JOINT_ORDER
from ..hdl.top import Config
from ..spinnaker import keys
from .scenario import PRESS_S, load, plan
from .simtop import SimTop

__all__ = ["run_cosim", "default_out", "FAST_CLK_HZ", "cosim_simulation"]

#: The clock of the fast mode (``--fast``): a tenth of the board's, every time constant of
#: the design scaled from it (``Config.clk_hz``).
FAST_CLK_HZ = 4.8e6


def default_out():
    """``build/sim``: where ``make sim`` writes."""
    return paths.build_dir("sim")


def top_config(clk_hz=None, time_scale_factor=keys.TIME_SCALE_FACTOR):
    """The top as the co-simulation builds it: the board's, at ``clk_hz`` (default the
    board's clock), with its gait pacing (``Config.gait_spacing_s``, ``gait_refresh_s``:
    network ticks of wall time) scaled to the run's time_scale_factor, as a user running
    the board at that factor would build it."""
    scale = time_scale_factor / keys.TIME_SCALE_FACTOR
    base = Config()
    return Config(clk_hz=base.clk_hz if clk_hz is None else float(clk_hz),
                  gait_spacing_s=base.gait_spacing_s * scale,
                  gait_refresh_s=None if base.gait_refresh_s is None
                  else base.gait_refresh_s * scale)


def cosim_simulation(clk_hz=None, *, traced=False, opt="-O2", params=None, pgo=False,
                     time_scale_factor=keys.TIME_SCALE_FACTOR):
    """The co-simulation's :class:`Simulation` (the top of :func:`top_config`, servo pins
    named by joint in the waveforms). ``pgo``: build with g++'s profile-guided
    optimisation, profiled on 0.3 s of the run it is built for."""
    cfg = top_config(clk_hz, time_scale_factor)
    profile = None
    if pgo:
        profile = {"test_module": "npod.sim.cosim",
                   "params": {"duration_s": 0.3, "windows": [], "progress": False,
                              "out": str(paths.build_dir("pgo_profile_run"))}}
    return cfg, Simulation(SimTop(cfg), "cosim", clk_hz=cfg.clk_hz, opt=opt, waves=traced,
                           names={"pwm_bus": list(JOINT_ORDER)}, params=params, pgo=profile)


def run_cosim(scenario_path, *, time_scale_factor=100, duration_s=None, seed=1,
              waves_window_ms=None, waves_ranges=(), out=None, progress=True, opt="-O2",
              spinn_ack_ns=0, clk_hz=None, traced=None, pgo=False):
    """Run one co-simulation; return the raw record (also written to ``out/raw.json``).

    Waveforms (FST, every signal, Verilator's tracer; ``out/waves/``):
    ``waves_window_ms``: from 2 ms before each switch's first press to this long after it
    (None: 13 ms, which shows the press and its bounce, the debounce and the gait packet
    on the wires, about 18 MB of FST at 48 MHz; 0: none);
    ``waves_ranges``: more windows, ``(from_s, to_s)`` in robot seconds.
    ``clk_hz``: the top's clock (default the board's 48 MHz; every time constant of the
    design is scaled from it). ``traced``: build with tracing even without a window
    (default: only when there is one).
    """
    scenario = load(scenario_path)
    p = plan(scenario, time_scale_factor)
    duration = p["end_s"] if duration_s is None else float(duration_s)
    if waves_window_ms is None:
        waves_window_ms = 13.0
    windows = []
    if waves_window_ms > 0:
        for i, ph in enumerate(p["phases"]):
            t = ph["press_s"][0]
            if t < duration:
                label = f"switch{i + 1}_{ph['from'] or 'home'}-{ph['gait']}"
                windows.append((round(max(0.0, t - 0.002) * 1e12),
                                round((t + waves_window_ms / 1e3) * 1e12), label))
    for k, (start, stop) in enumerate(waves_ranges, 1):
        windows.append((round(start * 1e12), round(stop * 1e12), f"range{k}_{start:g}-{stop:g}s"))
    windows = [(a, b, f"waves/{label}.fst") for a, b, label in windows]
    out = Path(out if out is not None else default_out()).resolve()   # the simulator
    # runs in its own build folder, so every path it gets is absolute
    out.mkdir(parents=True, exist_ok=True)
    for old in (out / "waves").glob("*.*") if (out / "waves").exists() else []:
        if old.suffix in (".fst", ".gtkw", ".vcd"):
            old.unlink()
    # Ref: docs/spec.md §5. The keys both ends use, from the one table (spinnaker/keys.py)
    # through the top's Config (the clock does not change them).
    kc = Config()
    link_keys = {"gait_key": kc.key_base | kc.gait_base, "gait_mask": keys.GAIT.mask,
                 "rx_key_base": kc.rx_key_base, "rx_key_mask": kc.rx_key_mask}
    cfg, sim = cosim_simulation(clk_hz, traced=bool(windows) if traced is None else traced,
                                opt=opt, pgo=pgo, time_scale_factor=time_scale_factor,
                                params={
        "plan": p, "duration_s": duration, "seed": seed, "out": str(out),
        "windows": windows, "press": PRESS_S, "keys": link_keys,
        "spinn_ack_ps": int(spinn_ack_ns * 1000),
        "progress_file": str(out / "progress.json"),
        "scenario_file": str(Path(scenario_path).resolve())})
    # The simulator's own output (cocotb's banner, log and results table) goes to
    # cosim.log in the output folder; the console gets a progress bar, drawn here from
    # what the simulation reports (progress.json), and the build's one line.
    log = out / "cosim.log"
    windows_at = [(a, b, out / rel) for a, b, rel in windows]
    _run_with_progress(lambda: sim.run("npod.sim.cosim", trace_windows=windows_at,
                                       log_file=log),
                       out / "progress.json", duration, progress)
    (out / "progress.json").unlink(missing_ok=True)
    return json.loads((out / "raw.json").read_text())


def _run_with_progress(run, progress_file, duration_s, show):
    """Run ``run()`` (the simulation) in a thread while a tqdm bar follows its progress."""
    import sys
    import threading

    from tqdm import tqdm
    progress_file.unlink(missing_ok=True)
    result = {}

    def target():
        try:
            run()
        except BaseException as exc:          # handed to the caller below
            result["error"] = exc

    thread = threading.Thread(target=target, daemon=True)
    thread.start()
    def read_state():
        try:
            return json.loads(progress_file.read_text())
        except (OSError, ValueError):
            return None                       # not started yet (building), or being written

    # The bar starts with the simulation, not with the build before it (its own line):
    # its elapsed time and estimate are then the simulation's.
    while thread.is_alive() and read_state() is None:
        thread.join(0.5)
    fmt = "{desc}: {n:.2f}/{total:.2f} s |{bar}| {elapsed}<{remaining} {postfix}"
    with tqdm(total=round(duration_s, 3), unit="s", desc="simulated robot time",
              file=sys.stderr, disable=not show, bar_format=fmt) as bar:
        while thread.is_alive():
            thread.join(0.5)
            state = read_state()
            if state is None:
                continue
            bar.n = round(min(state["simulated_s"], duration_s), 3)
            bar.set_postfix_str(f"{state['cycles'] / max(state['wall_s'], 1e-9) / 1e6:.2f} "
                                f"M cycles/s")
            bar.refresh()
    if "error" in result:
        raise result["error"]
