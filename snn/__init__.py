"""The spiking CPG of NeuroPod: the part SpiNNaker plays, as a numpy model.

Ref: docs/spec.md §4; Gutierrez-Galan et al., Neurocomputing 2020; Cuevas-Arteaga et
al., IWANN 2017. See ``snn/README.md``.

* :mod:`.neuron` -- ``IF_curr_exp`` parameters and the literal per-tick recipe.
* :mod:`.network` -- populations, projections, the vectorised tick engine.
* :mod:`.gaits` -- addresses, target patterns, the timing-neuron table, pattern checkers.
* :mod:`.cpg` -- the NeuroPod network and :class:`NeuroPodSNN` (``step`` / ``run``).
* :mod:`.transitions` -- switches, rapid gait changes, random sequences, margins.
* :mod:`.balance` -- leg geometry, stance rule, static stability margin.
* :mod:`.pynn_export` -- the same network on sPyNNaker, NEST and Brian2, or as a script.
* ``python -m npod.snn`` (``make snn``), ``python -m npod.snn.benchmark`` (``make bench``),
  ``python -m npod.snn.sweep``.
"""

from .neuron import IFCurrExp, IWANN2017, reference_run
from .network import Network, Simulator, SpikeRecord
from .gaits import GAITS, JOINTS, TARGET, TIMING, analyse, decode, settle_ticks, strict_gait
from .balance import Geometry, support_margin, track
from .cpg import Design, NeuroPodSNN, build_network, run, run_batch

__all__ = ["IFCurrExp", "IWANN2017", "reference_run", "Network", "Simulator",
           "SpikeRecord", "GAITS", "JOINTS", "TARGET", "TIMING", "analyse", "decode",
           "settle_ticks", "strict_gait", "Geometry", "support_margin", "track", "Design",
           "NeuroPodSNN", "build_network", "run", "run_batch"]
