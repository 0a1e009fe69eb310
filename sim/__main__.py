"""`make sim`: the full-system co-simulation and everything it writes to build/sim/.

    python -m npod.sim [--scenario FILE] [--duration S] [--time-scale-factor N]
                       [--waves-window MS] [--waves-range FROM:TO] [--fast | --clk-hz HZ]
                       [--seed N] [--out DIR] [--no-progress]
                       [--no-animation] [--no-physics]

After the co-simulation the physics twin (``sim/physics.py``) drives the body with the
pulse widths at the pins, unless ``--no-physics``.

Exit codes: 0 the run passed its checks at the pins; 1 it ran and a check failed; 2 wrong
arguments or scenario (one line naming it); 3 the simulation could not run to its end.
The output folder is written whole or not at all (:func:`npod.paths.staged_dir`).
"""

import argparse
import json
import math
import subprocess
import sys
import time
from pathlib import Path

from .. import paths
from ..cli import ArgumentParser
from .scenario import DEFAULT, MAX_ROBOT_S, load, plan

#: Exit code when the simulator could not build or run to the end.
EXIT_SIM_FAILED = 3


def _positive(kind, most=None):
    def check(text):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not math.isfinite(value) or value <= 0:
            raise argparse.ArgumentTypeError(f"must be > 0, not {text}")
        if most is not None and value > most:
            raise argparse.ArgumentTypeError(f"must be at most {most:g}, not {text}")
        return value
    return check


def _non_negative(text):
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value) or value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, not {text}")
    if value > MAX_ROBOT_S * 1e3:
        raise argparse.ArgumentTypeError(f"must be at most {MAX_ROBOT_S * 1e3:g}, not {text}")
    return value


def _time_range(text):
    try:
        start, stop = (float(x) for x in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not FROM:TO in seconds") from None
    if not (math.isfinite(start) and math.isfinite(stop)) or not 0 <= start < stop:
        raise argparse.ArgumentTypeError(f"{text!r}: needs 0 <= FROM < TO")
    return start, stop


def parser():
    p = ArgumentParser(
        prog="python -m npod.sim",
        description="NeuroPod full-system co-simulation: the Amaranth top under Verilator, "
                    "the spiking CPG as SpiNNaker on the 2-of-7 link, servos at the pins.")
    p.add_argument("--scenario", type=Path, default=DEFAULT,
                   help=f"scenario file (TOML; default {DEFAULT.relative_to(DEFAULT.parents[2])})")
    p.add_argument("--duration", type=_positive(float, MAX_ROBOT_S), default=None, metavar="S",
                   help="robot seconds to simulate (default: the whole scenario)")
    p.add_argument("--time-scale-factor", type=_positive(float, 10000), default=100.0,
                   metavar="N",
                   help="robot ms per network ms (default 100, as on the robot)")
    p.add_argument("--waves-window", type=_non_negative, default=None, metavar="MS",
                   help="waveform window after each switch's press, robot ms (default 13: the "
                        "press, the debounce and the gait packet; 0: no waveforms)")
    p.add_argument("--waves-range", type=_time_range, action="append", default=[],
                   metavar="FROM:TO", help="also record waveforms from FROM to TO robot "
                   "seconds (repeatable)")
    clock = p.add_mutually_exclusive_group()
    clock.add_argument("--clk-hz", type=_positive(float), default=None, metavar="HZ",
                       help="simulate the top at this clock (default the board's 48e6); "
                            "every time constant of the design is scaled from it")
    from .run import FAST_CLK_HZ
    clock.add_argument("--fast", action="store_const", dest="clk_hz", const=FAST_CLK_HZ,
                       help=f"the fast mode: --clk-hz {FAST_CLK_HZ:g} (faster than robot real time; "
                            "same packets, pulse widths in us and settle times)")
    p.add_argument("--seed", type=int, default=1,
                   help="seed of the button bounce and of the physics twin's feet (default 1)")
    p.add_argument("--out", type=Path, default=None, help="output folder (default build/sim)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-animation", action="store_true", help="skip the GIFs")
    p.add_argument("--no-physics", action="store_true",
                   help="skip the physics twin (MuJoCo) after the co-simulation")
    return p


#: What the physics twin writes; removed when it does not run, so no old ones stay.
PHYSICS_FILES = ("physics_gait.png", "physics_body.png", "physics.gif", "foot_contacts.json")


def _step(text, say):
    if say:
        print(text, file=sys.stderr, flush=True)


def write_outputs(raw, out, animation=True, physics=True, say=False):
    """The summary, the figures and, unless told not to, the animations and the physics
    twin, from a co-simulation's raw record; ``say``: one line per step on stderr."""
    from . import plots
    from .analysis import analyse_run, servo_commands_json
    summary, series = analyse_run(raw)
    commands = servo_commands_json(series["cmds"])
    (out / "servo_commands.json").write_text(json.dumps(commands) + "\n")
    for name in PHYSICS_FILES:
        (out / name).unlink(missing_ok=True)
    if physics:
        _step("[physics] the MuJoCo twin on the pins' widths, its figures"
              f"{' and animation' if animation else ''} (about 5 s)", say)
        cpu0 = time.process_time()
        from . import physics_plots
        from .physics import contact_events, report
        summary["physics"], trace = report(commands, summary)
        tick_s = summary["scenario"]["time_scale_factor"] / 1000.0
        (out / "foot_contacts.json").write_text(
            json.dumps({"tick_s": tick_s, "legs": contact_events(trace, tick_s)}) + "\n")
        physics_plots.gait(trace, series, summary, out / "physics_gait.png")
        physics_plots.body(trace, summary, out / "physics_body.png")
        if animation:
            physics_plots.animation(trace, summary, out / "physics.gif")
        # The twin's whole cost: import, simulation, figures, pictures.
        summary["physics"]["total_cpu_s"] = round(time.process_time() - cpu0, 2)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    _step(f"[plots] raster, gait diagram, joint angles{', animation' if animation else ''}"
          f" (about {3 if animation else 2} s)", say)
    plots.raster(raw, summary, out / "raster.png")
    plots.gait_diagram(series, summary, out / "gait_diagram.png")
    plots.joint_angles(series, summary, out / "joint_angles.png")
    if animation:
        plots.animation(series, summary, out / "hexapod.gif")
    return summary


def main(argv=None):
    args = parser().parse_args(argv)
    try:
        scenario = load(args.scenario)
    except ValueError as exc:
        parser().error(str(exc))
    length = plan(scenario, args.time_scale_factor)["end_s"]
    if args.duration is None and not length <= MAX_ROBOT_S:
        parser().error(f"scenario {args.scenario} lasts {length:g} s of robot time at "
                       f"--time-scale-factor {args.time_scale_factor:g}, more than the "
                       f"{MAX_ROBOT_S:g} s a run may take: shorten it or give --duration")
    from .run import default_out, run_cosim
    try:
        out = paths.check_output_dir(args.out or default_out())
    except paths.OutputDirError as exc:
        parser().error(str(exc))
    t0 = time.perf_counter()
    # Everything goes into a fresh folder that replaces build/sim only when the run and
    # its plots are done: an interrupted or failed run leaves the last one whole.
    try:
        with paths.staged_dir(out) as stage:
            raw = run_cosim(args.scenario, time_scale_factor=args.time_scale_factor,
                            duration_s=args.duration, seed=args.seed,
                            waves_window_ms=args.waves_window,
                            waves_ranges=args.waves_range, out=stage,
                            progress=not args.no_progress, clk_hz=args.clk_hz)
            summary = write_outputs(raw, stage, animation=not args.no_animation,
                                    physics=not args.no_physics,
                                    say=not args.no_progress)
    except (RuntimeError, OSError, AssertionError, ValueError,
            subprocess.CalledProcessError) as exc:
        lines = str(exc).strip().splitlines() or [type(exc).__name__]
        print(f"python -m npod.sim: the simulation failed, {out} is as it was: {lines[0]}",
              file=sys.stderr)
        # The simulator's log went with the unfinished folder: show its end here.
        for line in lines[1:]:
            print(f"    {line}", file=sys.stderr)
        return EXIT_SIM_FAILED
    print(f"\nscenario {summary['scenario']['name']}: {summary['simulated_s']} s of robot time "
          f"in {summary['wall_s']} s ({summary['cycles_per_s'] / 1e6:.2f} M cycles/s, "
          f"{summary['cycles_per_cpu_s'] / 1e6:.2f} M per CPU-second; "
          f"{summary['robot_s_per_cpu_s']} robot s per CPU-second at "
          f"{summary['scenario']['clk_hz'] / 1e6:g} MHz)")
    for ph in summary["phases"]:
        print(f"  {ph['gait']:5s} seen {str(ph['seen']):5s} {'ok' if ph['ok'] else 'WRONG'}"
              f"  speed {ph['speed_cm_s']} cm/s  margin {ph['min_balance_margin_mm']} mm")
    for sw in summary["switches"]:
        print(f"  {sw['from']:>5s} -> {sw['to']:5s} settles in "
              f"{sw.get('settle_ms_network')} ms network ({sw.get('settle_ms_wall')} ms robot)")
    print(f"  pulses {summary['pins']}, balance margin {summary['balance_margin_mm']} mm")
    phys = summary.get("physics")
    if phys:
        print(f"  physics twin ({phys['steps']} steps of {phys['timestep_s'] * 1e3:g} ms in "
              f"{phys['cpu_s']} s CPU; with its figures {phys['total_cpu_s']} s):")
        for ph in phys["phases"]:
            print(f"    {ph['gait']:5s} forward {ph['forward_speed_cm_s']} cm/s, lateral "
                  f"{ph['lateral_drift_mm']} mm, turn {ph['turn_deg']} deg, roll/pitch max "
                  f"{ph['max_roll_deg']}/{ph['max_pitch_deg']} deg, "
                  f"{'FELL (' + ph['fell_how'] + ')' if ph['fell'] else 'upright'}, "
                  f"{'a foot dragged' if ph['dragged'] else 'no drag'}, duty "
                  + " ".join(f"{leg} {v:.2f}" for leg, v in ph["duty_factor"].items()))
    print(f"wrote {out} (total {time.perf_counter() - t0:.0f} s)")
    ok = all(p["ok"] for p in summary["phases"]) and all(s["ok"] for s in summary["switches"]) \
        and summary["stable"] and not summary["pins"]["bad_width"] \
        and not summary["pins"]["bad_frame"] \
        and not (summary.get("physics") or {}).get("fell", False)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
