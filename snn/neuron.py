"""The ``IF_curr_exp`` neuron: parameters, their checks, and the per-tick coefficients.

Ref: docs/spec.md §4 (how sPyNNaker steps ``IF_curr_exp`` each tick; IWANN 2017 Table 1).

One tick ``t`` of length ``dt`` does, in this order:

1. synaptic currents: ``I <- I*d + W*init`` with ``d = exp(-dt/tau_syn)`` and
   ``init = (tau_syn/dt)*(1-d)``; ``W`` is the summed weight (nA) of the spikes due at t;
2. if not refractory: ``alpha = (I_E - I_I + i_offset)*R + v_rest`` with
   ``R = tau_m/cm`` and ``V <- alpha - exp(-dt/tau_m)*(alpha - V)``; while refractory ``V``
   is held and the countdown decrements (the currents still decay);
3. if ``V >= v_thresh``: ``V <- v_reset``, refractory for ``ceil(tau_refrac/dt)`` ticks,
   spike.

This is the order of sPyNNaker's C code (``neuron_impl_standard.h``: the input of the
tick is added to the synaptic state, the neuron is updated with it, the threshold is
checked, then the input decays), and its refractory rule (``neuron_model_lif_impl.h``:
the countdown is set to ``ceil(tau_refrac/dt)`` at a spike and a neuron integrates only
when it is 0, so with 2 ms it is held for the two ticks after the spike); see the
README, "sPyNNaker".

:func:`reference_run` is that recipe written out literally for one neuron, in plain
Python: the vectorised engine (:mod:`.network`) is tested against it.
"""

import math
from dataclasses import dataclass, fields

__all__ = ["IFCurrExp", "IWANN2017", "Coefficients", "reference_run", "delay_ticks"]


def _number(name, value):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{name} must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return value


@dataclass(frozen=True)
class IFCurrExp:
    """Parameters of PyNN's ``IF_curr_exp``, in PyNN units (nF, ms, mV, nA).

    The defaults are the IWANN 2017 values the NeuroPod network uses (docs/spec.md §4).

    Raises
    ------
    ValueError
        If a value is not a finite number, a capacitance or time constant is not
        positive, ``tau_refrac`` is negative, or ``v_reset`` is not below ``v_thresh``.
        The message names the parameter and the value given.
    """

    cm: float = 0.25
    tau_m: float = 20.0
    tau_refrac: float = 2.0
    v_reset: float = -68.0
    v_rest: float = -65.0
    v_thresh: float = -50.0
    tau_syn_E: float = 5.0
    tau_syn_I: float = 5.0
    i_offset: float = 0.0

    def __post_init__(self):
        for f in fields(self):
            object.__setattr__(self, f.name, _number(f.name, getattr(self, f.name)))
        for name, unit in (("cm", "nF"), ("tau_m", "ms"), ("tau_syn_E", "ms"),
                           ("tau_syn_I", "ms")):
            value = getattr(self, name)
            if value <= 0:
                raise ValueError(f"{name} must be > 0 {unit}, got {value!r}")
        if self.tau_refrac < 0:
            raise ValueError(f"tau_refrac must be >= 0 ms, got {self.tau_refrac!r}")
        if self.v_reset >= self.v_thresh:
            raise ValueError(f"v_reset ({self.v_reset!r} mV) must be below v_thresh "
                             f"({self.v_thresh!r} mV)")

    def as_pynn(self):
        """The parameters as the keyword arguments of ``sim.IF_curr_exp``."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def coefficients(self, dt=1.0):
        """The per-tick constants of the update for a tick of ``dt`` ms."""
        return Coefficients.of(self, dt)


#: IWANN 2017, Table 1 (docs/spec.md §4).
IWANN2017 = IFCurrExp()


def _check_dt(dt):
    dt = _number("dt", dt)
    if dt <= 0:
        raise ValueError(f"dt must be > 0 ms, got {dt!r}")
    return dt


@dataclass(frozen=True)
class Coefficients:
    """Per-tick constants of the exact update (docs/spec.md §4), for one parameter set.

    Members
    -------
    em : float
        ``exp(-dt/tau_m)``.
    R : float
        ``tau_m/cm`` (MOhm, so that nA * MOhm = mV).
    dec_E, dec_I : float
        ``exp(-dt/tau_syn)`` per receptor.
    init_E, init_I : float
        ``(tau_syn/dt)*(1-dec)``: the current added by a spike of weight 1 nA.
    n_refrac : int
        ``ceil(tau_refrac/dt)``: ticks a neuron is held after a spike.
    """

    em: float
    R: float
    dec_E: float
    dec_I: float
    init_E: float
    init_I: float
    n_refrac: int

    @classmethod
    def of(cls, p, dt=1.0):
        dt = _check_dt(dt)
        dec_E = math.exp(-dt / p.tau_syn_E)
        dec_I = math.exp(-dt / p.tau_syn_I)
        # A tiny tolerance so that 2.0/1.0 is 2 ticks, not 3 by rounding noise.
        n_refrac = max(0, math.ceil(p.tau_refrac / dt - 1e-9))
        return cls(em=math.exp(-dt / p.tau_m), R=p.tau_m / p.cm,
                   dec_E=dec_E, dec_I=dec_I,
                   init_E=(p.tau_syn_E / dt) * (1.0 - dec_E),
                   init_I=(p.tau_syn_I / dt) * (1.0 - dec_I),
                   n_refrac=n_refrac)


def delay_ticks(delay, dt=1.0):
    """A synaptic delay in ms as whole ticks (rounded), checked to be at least 1.

    Raises
    ------
    ValueError
        If the delay is not a finite number or rounds to fewer than one tick.
    """
    dt = _check_dt(dt)
    delay = _number("delay", delay)
    ticks = int(round(delay / dt))
    if ticks < 1:
        raise ValueError(f"delay must be at least one tick ({dt!r} ms), got {delay!r} ms")
    return ticks


def reference_run(params, ticks, *, v_init=None, exc=None, inh=None, dt=1.0):
    """Step one neuron literally as docs/spec.md §4 says; the yardstick for the engine.

    Parameters
    ----------
    params : IFCurrExp
    ticks : int
        Number of ticks to run.
    v_init : float
        Membrane potential before tick 0 (default ``v_rest``).
    exc, inh : dict of int to float
        Summed weight (nA) of the excitatory / inhibitory spikes due at each tick.

    Returns
    -------
    v : list of float
        Membrane potential before each tick's update (what sPyNNaker records).
    spikes : list of int
        Ticks at which the neuron fired.
    """
    c = Coefficients.of(params, dt)
    exc = exc or {}
    inh = inh or {}
    v = params.v_rest if v_init is None else float(v_init)
    i_e = i_i = 0.0
    refrac = 0
    trace, spikes = [], []
    for t in range(ticks):
        trace.append(v)
        i_e = i_e * c.dec_E + exc.get(t, 0.0) * c.init_E
        i_i = i_i * c.dec_I + inh.get(t, 0.0) * c.init_I
        if refrac <= 0:
            alpha = (i_e - i_i + params.i_offset) * c.R + params.v_rest
            v = alpha - c.em * (alpha - v)
        else:
            refrac -= 1
        if v >= params.v_thresh:
            v = params.v_reset
            refrac = c.n_refrac
            spikes.append(t)
    return trace, spikes
