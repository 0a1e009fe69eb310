"""NeuroPod, open: the importable name of this repository.

The repository keeps the layout its users know (``hdl/``, ``snn/``, ``sim/``,
``testbench/`` at the top), but ``hdl``, ``snn`` and ``neuropod`` are taken on PyPI by
unrelated projects. So every part is imported under this one prefix, which is free on
PyPI: ``npod.hdl``, ``npod.snn``, ``npod.sim``, ``npod.testbench``. This package has no
code of its own; it only makes the top-level folders its subpackages.
"""

import os as _os

#: The repository root: its folders with an ``__init__.py`` are this package's parts.
ROOT = _os.path.dirname(_os.path.dirname(_os.path.abspath(__file__)))

__path__.append(ROOT)
