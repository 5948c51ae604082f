"""What accuracy costs (issue 5): error against reference data versus wall time, compile
time and memory for resolution, kernel, density method, viscosity, dt factor, precision and
neighbour policy, on the dam break (Martin & Moyce, Buchner), the hydrostatic tank, the
Taylor-Green vortex and the solitary wave.

Writes out/results.nc (one ``run`` dimension, case/setting/resolution coordinates),
out/results.md (table and observed orders) and out/pareto*.png.  The sweep itself lives in
sweep.py here; ``--help`` lists the options (``--quick``, ``--cases``, ``--settings``,
``--resolutions``, ``--repeats``).

Usage:  python experiments/accuracy_cost/run.py [--quick] [--cases dam_break,hydrostatic]
                                               [--resolutions dam_break:10,20,40,80]
"""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))     # the repository root: experiments.*

from experiments.accuracy_cost.sweep import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
