"""g(r) sampled during a run, averaged over frames and written to ``rdf.csv``.

Columns: ``r [length]``, ``g``, ``g_err`` (standard error from the frame-to-frame scatter;
``nan`` for one frame). The accumulator's state is saved in checkpoints, so a resumed run
keeps averaging where it stopped.
"""

import os
from pathlib import Path

import numpy as np

from ..analysis.rdf import RDFAccumulator
from ..errors import ConfigError, Problem
from .sections import RDFOutput
from ..triggers import Periodic
from .outdir import RDF
from .writer import Writer, register_writer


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


def _selection_problems(section, sim) -> list:
    """Problems of ``[output.rdf]``'s particle selection in the built system."""
    s = sim.state
    off = " (or set output.rdf.every = 0)"
    if section.types is None:
        if s.n < 2:
            return [Problem("output.rdf", f"g(r) of all particles needs at least 2 particles; "
                            f"the system has {s.n}{off}")]
        return []
    names = list(s.type_names)
    count = {t: int(np.count_nonzero(s.typeid == names.index(t))) if t in names else 0
             for t in section.types}
    a, b = section.types
    if a == b:
        if count[a] < 2:
            return [Problem("output.rdf.types", f"a same-type g(r) needs at least 2 particles "
                            f"of type {a!r}; the system has {count[a]}{off}", section.types)]
        return []
    return [Problem("output.rdf.types", f"no particle of type {t!r} in the system: a g(r) "
                    f"between types {a!r} and {b!r} needs at least one of each{off}",
                    section.types) for t in (a, b) if count[t] == 0]


@register_writer
class RDFWriter(Writer):
    """g(r) as an operation (``[output.rdf]``, ``rdf.csv``): :meth:`write` samples the
    configuration, :meth:`flush` writes the average so far.

    The runner flushes before each checkpoint, whose ``extra/rdf`` group keeps the
    accumulator (:meth:`state_dict`), so a resumed run keeps averaging where it stopped.
    It is not sampled at the last step unless its trigger fires there.

    Parameters
    ----------
    r_max : float
        Largest distance [internal length].
    bins : int
    type_pair : (str, str), optional
    path : path-like, optional
        Default ``rdf.csv`` in the directory given to :meth:`open`.
    units : UnitSystem, optional
    trigger : Trigger or int, optional
        When :meth:`Simulation.run <dissipy.Simulation.run>` samples (default every step).
    """

    name = "rdf"
    section = RDFOutput
    filename = RDF
    final = False

    def __init__(self, r_max, bins=100, type_pair=None, path=None, units=None, *,
                 trigger=None):
        super().__init__(path, units, trigger)
        self.r_max, self.bins = r_max, bins
        self.type_pair = tuple(type_pair) if type_pair else None
        self.acc = RDFAccumulator(r_max, bins, self.type_pair)
        self.sampler = None

    @classmethod
    def from_config(cls, section, cfg, sim, units):
        """Off when ``every`` is 0; ``r_max`` defaults to ``min(3 r_cut, 0.99 L/2)``.

        What only the built system can check is checked here, before any file is written:
        ``r_max`` against the box, and that the particles selected (``types``, default all)
        make a g(r): two of one set, or one of each of two sets.
        """
        if not section.every:
            return None
        problems = []
        limit = sim.box.max_cutoff()
        if section.r_max is None:
            r = min(3.0 * sim.r_cut, 0.99 * limit)
        else:
            r = units.to_internal(section.r_max, "length")
            if r >= limit:
                problems.append(Problem("output.rdf.r_max", f"must be below half the "
                                        f"shortest periodic box edge "
                                        f"({units.from_internal(limit, 'length'):g})",
                                        section.r_max))
        problems.extend(_selection_problems(section, sim))
        if problems:
            raise ConfigError(problems, cfg.source)
        return cls(r, section.bins, section.types, units=units,
                   trigger=Periodic(section.every))

    def open(self, directory=None, units=None, resume_step=None) -> None:
        """Set where ``rdf.csv`` goes (written by :meth:`flush`); resuming, a missing file is
        noted (it is written again from the checkpoint's average at the next flush)."""
        super().open(directory, units, resume_step)
        saved = (self.saved_state or {}).get("attrs", {})
        if resume_step is not None and not self.path.exists() and saved.get("n_frames", 0):
            self.note(f"{self.path.name} was missing: it is written again from the "
                      f"checkpoint's average of {int(saved['n_frames'])} frames at the next "
                      "output")
        self.sampler = RDFSampler(self.path, self.units, self.r_max, self.bins, self.type_pair)
        self.sampler.acc = self.acc

    def write(self, sim) -> None:
        """Add the current configuration to the average."""
        self.ensure_open()
        self.sampler.sample(sim)

    def flush(self) -> None:
        """Write the current average (atomically); nothing before the first sample."""
        self.ensure_open()
        self.sampler.write()

    def state_dict(self) -> dict:
        """Accumulator state for checkpoints."""
        self.ensure_open()
        return self.sampler.state_dict()

    def load_state_dict(self, state: dict) -> None:
        """Restore :meth:`state_dict` output."""
        self.ensure_open()
        self.sampler.load_state_dict(state)
