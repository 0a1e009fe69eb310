"""What the co-simulation shows, judged at the servo pins.

From ``raw.json`` (written by :mod:`npod.sim.cosim`):

* every pulse at a pin must be one of its channel's three calibrated widths and every
  frame exactly one frame long (a pulse cut short or doubled would break that);
* the width changes at the pins become FW/BW events on the network's tick grid, and the
  spiking CPG's own pattern checker (``snn.gaits``) names the gait of each phase and
  measures each switch's settle time, from the button press;
* the servo model turns the widths into joint angles, from which come the balance
  margin (``sim.servo.Legs``) and the body's forward speed.
"""

import os

import numpy as np

from ..hdl.calibration import JOINT_ORDER
from ..hdl.pwm import Action, frame_cycles, width_table
from ..snn.gaits import analyse, fw_events, pattern, settle_ticks, strict_gait
from .kinematics import LEGS, Legs, ServoBank

__all__ = ["analyse_run", "PAPER_SPEED_CM_S"]

#: The paper's theoretical maximum speed of the robot.
PAPER_SPEED_CM_S = 1.66


def _relative(path):
    """``path`` relative to the current folder when it lies inside it (the repository,
    through make), else as given: no absolute path of this machine in a summary."""
    if path is None:
        return None
    rel = os.path.relpath(path)
    return path if rel.startswith("..") else rel


def _widths(clk_hz, frame_hz=50.0):
    """The calibrated widths and the frame, in cycles, as the PWM block computes them."""
    return width_table(clk_hz), frame_cycles(clk_hz, frame_hz)


def pulse_checks(pulses, widths, frame_cycles):
    """Count pulses whose width is not a calibrated one, and frames of the wrong length."""
    bad_width = bad_frame = total = 0
    for ch, plist in enumerate(pulses):
        allowed = set(widths[ch].values())
        total += len(plist)
        bad_width += sum(1 for _, w in plist if w not in allowed)
        rises = [r for r, _ in plist]
        bad_frame += sum(1 for a, b in zip(rises, rises[1:]) if b - a != frame_cycles)
    return {"pulses": total, "bad_width": bad_width, "bad_frame": bad_frame}


def commands(pulses, widths, clk_hz, reset_cycles=0):
    """Per channel, every change of width at the pin: ``[(time_s, width_us, action)]``."""
    out = []
    for ch, plist in enumerate(pulses):
        action_of = {w: a for a, w in widths[ch].items()}
        prev, changes = None, []
        for rise, w in plist:
            if w != prev:
                changes.append((rise / clk_hz, w / clk_hz * 1e6, action_of.get(w)))
                prev = w
        out.append(changes)
    return out


def pin_spikes(cmds, tick_s):
    """FW/BW width changes at the pins as a spike map ``address -> ticks``."""
    spikes = {a: [] for a in range(24)}
    for ch, changes in enumerate(cmds):
        for t, _, action in changes:
            if action == Action.FW:
                spikes[ch].append(int(t // tick_s))
            elif action == Action.BW:
                spikes[12 + ch].append(int(t // tick_s))
    return spikes


def servo_angles(pulses, widths, frame_cycles, clk_hz, end_s):
    """Joint angles per frame from the pins: ``(times, angles[frames, 12])``."""
    bank = ServoBank()
    frame_s = frame_cycles / clk_hz
    n = int(end_s / frame_s)
    home = np.array([widths[ch][Action.HOME] for ch in range(12)], float)
    grid = np.tile(home, (n, 1))
    first = min((p[0][0] for p in pulses if p), default=0)
    for ch, plist in enumerate(pulses):
        for rise, w in plist:
            k = int(round((rise - first) / frame_cycles))
            if 0 <= k < n:
                grid[k:, ch] = w
    grid_us = grid / clk_hz * 1e6
    times = first / clk_hz + np.arange(n) * frame_s
    angles = np.array([bank.frame(grid_us[k], frame_s) for k in range(n)])
    return times, angles, grid_us


def balance_and_speed(times, angles, legs=None):
    legs = legs or Legs()
    margins = np.array([legs.margin(a) for a in angles])
    speed = np.zeros(len(times))
    for k in range(1, len(times)):
        dt = times[k] - times[k - 1]
        vs = [-(legs.foot(angles[k], leg)[1] - legs.foot(angles[k - 1], leg)[1]) / dt
              for leg in LEGS
              if not legs.lifted(angles[k], leg) and not legs.lifted(angles[k - 1], leg)]
        speed[k] = np.mean(vs) if vs else 0.0
    return margins, speed


def analyse_run(raw):
    """The summary of a run (a dict ready for ``summary.json``) and the series for plots."""
    cfg = raw["config"]
    plan = raw["plan"]
    clk = cfg["clk_hz"]
    tsf = plan["time_scale_factor"]
    tick_s = plan["tick_s"]
    widths, frame_cycles = _widths(clk)
    pulses = [[tuple(p) for p in ch] for ch in raw["pulses"]]
    checks = pulse_checks(pulses, widths, frame_cycles)
    cmds = commands(pulses, widths, clk)
    spikes = pin_spikes(cmds, tick_s)
    events = fw_events(spikes)
    times, angles, grid_us = servo_angles(pulses, widths, frame_cycles, clk,
                                          raw["simulated_s"])
    margins, speed = balance_and_speed(times, angles)

    presses = raw["presses"]
    phases, switches = [], []
    end_tick = int(raw["simulated_s"] // tick_s)
    for i, ph in enumerate(plan["phases"]):
        start_s, end_s = ph["start_s"], min(ph["end_s"], raw["simulated_s"])
        if start_s >= raw["simulated_s"]:
            break
        period, _ = pattern(ph["gait"])
        stop = min(int(end_s // tick_s), end_tick)
        tail = 3 * period
        window = max(stop - tail, int(start_s // tick_s))
        rep = analyse(spikes, window, stop)
        # The strict checker: FW exactly the gait's pattern, nothing superposed, and
        # every BW exactly one tick after its FW (snn.gaits.strict_gait).
        strict = strict_gait(spikes, window, stop)
        in_phase = (times >= start_s) & (times < end_s)
        # Speed over the settled part: the last three cycles.
        settled = (times >= end_s - tail * tick_s) & (times < end_s)
        phases.append({
            "gait": ph["gait"], "start_s": round(start_s, 4), "end_s": round(end_s, 4),
            "seen": rep.gait, "period_ticks": rep.period,
            "strict": strict is not None and strict[0] == ph["gait"],
            "ok": rep.gait == ph["gait"] and strict is not None and strict[0] == ph["gait"],
            "min_balance_margin_mm": round(float(margins[in_phase].min()), 2)
            if in_phase.any() else None,
            "speed_cm_s": round(float(speed[settled].mean()) / 10.0, 3)
            if settled.any() else None,
        })
        # The press that chose this gait: the last of the phase's presses.
        chosen = [p for p in presses if p[2] == ph["gait"] and start_s - 1e-9 <= p[0] < end_s]
        if not chosen:
            continue
        t_press = chosen[-1][0]
        switch_tick = int(t_press // tick_s)
        settle = settle_ticks(events, ph["gait"], switch_tick, stop, tail=tail)
        entry = {"from": ph["from"] or "home", "to": ph["gait"], "press_s": round(t_press, 4),
                 "presses": len(chosen), "settle_ticks": settle}
        if settle is not None:
            settled_tick = switch_tick + settle
            t_first = min((t for ch in cmds for t, _, a in ch
                           if a in (Action.FW, Action.BW) and int(t // tick_s) >= settled_tick),
                          default=None)
            if t_first is not None:
                wall_ms = (t_first - t_press) * 1e3
                entry["settle_ms_wall"] = round(wall_ms, 2)
                entry["settle_ms_network"] = round(wall_ms / tsf, 3)
        entry["ok"] = entry.get("settle_ms_network") is not None and \
            entry["settle_ms_network"] <= 23.0
        switches.append(entry)

    summary = {
        "scenario": {"name": plan["name"], "file": _relative(cfg.get("scenario_file")),
                     "time_scale_factor": tsf, "clk_hz": clk, "seed": cfg["seed"],
                     "phases": [{k: ph[k] for k in ("gait", "start_s", "end_s", "buttons")}
                                for ph in plan["phases"]]},
        "phases": phases,
        "switches": switches,
        # None if any switch did not settle (its entry says so).
        "worst_settle_ms_network": None if not switches or any(
            s.get("settle_ms_network") is None for s in switches)
        else max(s["settle_ms_network"] for s in switches),
        "balance_margin_mm": round(float(margins.min()), 2),
        "stable": bool(margins.min() > 0),
        "pins": checks,
        "link": raw["link"],
        "unknown_packets_from_fpga": len(raw["unknown_packets"]),
        # Output keys sent that the FPGA's receive key filter (Config.rx_key_*) drops.
        "outputs_the_fpga_drops": len(raw["outputs_the_fpga_drops"]),
        "paper_speed_cm_s": PAPER_SPEED_CM_S,
        "simulated_s": round(raw["simulated_s"], 4),
        "wall_s": round(raw["wall_s"], 2),
        "cycles": raw["cycles"],
        "cycles_per_s": round(raw["cycles"] / raw["wall_s"]),
        "cpu_s": round(raw["cpu_s"], 2),
        "cycles_per_cpu_s": round(raw["cycles"] / raw["cpu_s"]),
        "robot_s_per_cpu_s": round(raw["simulated_s"] / raw["cpu_s"], 3),
        # Relative to the output folder, which holds them: the record stays true when the
        # folder is moved or read on another machine.
        "waves": [os.path.relpath(w, cfg["out"]) for w in raw["waves"]],
    }
    series = {"times": times, "angles": angles, "margins": margins, "speed": speed,
              "grid_us": grid_us, "spikes": spikes, "cmds": cmds}
    return summary, series


def servo_commands_json(cmds):
    """``servo_commands.json``: per channel, every width change ``[time_s, width_us]``."""
    return {name: [[round(t, 6), round(w, 3)] for t, w, _ in cmds[ch]]
            for ch, name in enumerate(JOINT_ORDER)}
