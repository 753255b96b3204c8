"""g(r) sampled during a run, averaged over frames and written to ``rdf.csv``.

Columns: ``r [length]``, ``g``, ``g_err`` (standard error from the frame-to-frame scatter;
``nan`` for one frame). The accumulator's state is saved in checkpoints, so a resumed run
keeps averaging where it stopped.
"""

import os
from pathlib import Path

import numpy as np

from ..analysis.rdf import RDFAccumulator


class RDFSampler:
    """Accumulate g(r) from a simulation.

    Parameters
    ----------
    path : path-like
        The CSV file written by :meth:`write`.
    units : UnitSystem
    r_max : float
        Largest distance [internal length].
    bins : int
    type_pair : (str, str), optional
    """

    def __init__(self, path, units, r_max, bins, type_pair=None):
        self.path = Path(path)
        self.units = units
        self.acc = RDFAccumulator(r_max, bins, type_pair)

    def sample(self, sim) -> None:
        """Add the current configuration."""
        s = sim.state
        types = None
        if self.acc.type_pair is not None:
            types = np.asarray(s.type_names, dtype=object)[s.typeid]
        self.acc.add(s.positions, sim.box.L, sim.box.periodic, types=types,
                     box_lo=sim.box.lo_array)

    def write(self) -> None:
        """Write the current average (atomically); nothing before the first sample."""
        if self.acc.n_frames == 0:
            return
        r, g, err = self.acc.result()
        r = self.units.from_internal(r, "length")
        tmp = self.path.with_name(self.path.name + ".tmp")
        label = self.units.label("length")
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(f"# dissipy g(r), {self.acc.n_frames} frames; units = {self.units.name}\n")
            f.write(f"r [{label}],g [1],g_err [1]\n")
            for row in zip(r, g, err):
                f.write(",".join(repr(float(x)) for x in row) + "\n")
        os.replace(tmp, self.path)

    def state_dict(self) -> dict:
        """Accumulator state for checkpoints."""
        return {"arrays": {"mean": self.acc._mean, "m2": self.acc._m2},
                "attrs": {"n_frames": int(self.acc.n_frames)}}

    def load_state_dict(self, d: dict) -> None:
        """Restore :meth:`state_dict` output."""
        self.acc._mean = np.array(d["arrays"]["mean"], dtype=np.float64)
        self.acc._m2 = np.array(d["arrays"]["m2"], dtype=np.float64)
        self.acc.n_frames = int(d["attrs"]["n_frames"])
