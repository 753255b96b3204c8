"""``thermo.csv``: one row of observables per output step, in the input's units.

Format: a comment line recording the dissipy version and the unit system (``# ...``), one
header row naming each column with its unit (``T_kin [K]``), then one row per output step,
flushed as it is written (a run that stops leaves a readable file). Read it with
:func:`read_thermo`, ``pandas.read_csv(path, comment="#")`` or
``numpy.genfromtxt(path, delimiter=",", names=True, skip_header=1)``.

Resuming (:func:`check_resume`), the file is compared with the checkpoint's record of the
rows written: a row cut mid-line or otherwise damaged, rows after the checkpoint's step and
repeated steps are removed, missing rows are reported; a file whose header names other
columns than the ones the checkpoint recorded is refused (move it away to start a new one).
"""

import json
import os
from pathlib import Path

import numpy as np

from .. import __version__
from ..errors import InputError
from .sections import ThermoOutput
from .outdir import THERMO
from .writer import (StepRecord, Writer, describe_steps, dropped_and_compared, register_writer,
                     saved_steps)

#: dimension of the columns of :func:`dissipy.analysis.thermo.thermo_quantities`
COLUMN_DIMENSIONS = {"step": "1", "time": "time", "T_kin": "temperature",
                     "T_conf": "temperature", "pressure": "pressure", "pressure_all": "pressure",
                     "E_pot": "energy", "E_kin": "energy", "E_total": "energy",
                     # DPDE (dissipy.analysis.thermo.dpde_quantities)
                     "T_int": "temperature", "T_int_mean": "temperature", "E_int": "energy",
                     "E_drift": "1",  # relative drift of E_total, (E - E_0) / |E_0|
                     "rejected": "1", "negative_moves": "1",  # cumulative counts
                     "rejection_rate": "1", "rejection_rate_mech": "1",
                     "rejection_rate_cond": "1",
                     "E_projection": "energy", "E_projection_sum": "energy",
                     # SDPD and adaptive resolution: the mean kernel density, a mass density
                     "rho_mean": "mass/length^3"}


def column_dimension(name: str) -> str:
    """Dimension of a thermo column; later models' columns follow the naming rules.

    ``T_*`` temperatures, ``E_*``/``U_*`` energies, ``P_*``/``pressure*`` pressures,
    ``p_*`` momenta, ``rho*`` number densities; modifier columns by suffix (``*_work``,
    ``*_heat``, ``*_potential``, ``*_energy`` energies, ``*_position`` lengths, ``*_impulse``
    momenta, ``*_pressure`` pressures, ``*_rate`` per time, ``*_temperature``); anything else is
    dimensionless.
    """
    if name in COLUMN_DIMENSIONS:
        return COLUMN_DIMENSIONS[name]
    rules = (("T_", "temperature"), ("E_", "energy"), ("U_", "energy"), ("P_", "pressure"),
             ("pressure", "pressure"), ("p_", "momentum"), ("rho", "1/length^3"))
    for prefix, dim in rules:
        if name.startswith(prefix):
            return dim
    # modifiers' columns (dissipy.dynamics.modifiers): <name>_<quantity>
    suffixes = (("_work", "energy"), ("_heat", "energy"), ("_potential", "energy"),
                ("_energy", "energy"), ("_position", "length"), ("_impulse", "momentum"),
                ("_pressure", "pressure"), ("_rate", "1/time"), ("_temperature", "temperature"))
    for suffix, dim in suffixes:
        if name.endswith(suffix):
            return dim
    return "1"


def _header(columns, units) -> str:
    return ",".join(f"{c} [{units.label(column_dimension(c))}]" for c in columns)


def _format(x) -> str:
    if isinstance(x, (int,)) and not isinstance(x, bool):
        return str(x)
    return repr(float(x))


def read_thermo(path) -> tuple:
    """``(columns, units, rows)`` of a thermo file: names, unit labels, list of float lists."""
    columns, labels, rows = [], [], []
    with open(path, encoding="utf-8") as f:
        for line in f:
            if line.startswith("#") or not line.strip():
                continue
            if not columns:
                for cell in line.strip().split(","):
                    name, _, unit = cell.partition(" [")
                    columns.append(name)
                    labels.append(unit.rstrip("]"))
                continue
            rows.append([float(x) for x in line.strip().split(",")])
    return columns, labels, rows


def truncate_after(path, step: int) -> None:
    """Drop rows with ``step`` greater than ``step`` (rewritten atomically)."""
    path = Path(path)
    lines = path.read_text(encoding="utf-8").splitlines(keepends=True)
    keep, header_seen = [], False
    for line in lines:
        if line.startswith("#") or not header_seen:
            keep.append(line)
            header_seen = header_seen or not line.startswith("#")
            continue
        try:
            row_step = int(float(line.split(",", 1)[0]))
        except ValueError:
            continue  # a torn last line
        if row_step <= step and line.endswith("\n"):
            keep.append(line)
    if keep != lines:
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text("".join(keep), encoding="utf-8")
        os.replace(tmp, path)


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def _difference(names, columns) -> str:
    """``"column 3 is 'T_zz', not 'T_kin'; ..."``: where a header differs from ``columns``."""
    columns = list(columns)
    diff = [f"column {k + 1} is {a!r}, not {b!r}"
            for k, (a, b) in enumerate(zip(names, columns)) if a != b][:3]
    if len(names) != len(columns):
        diff.append(f"{len(names)} columns, not {len(columns)}")
    return "; ".join(diff)


def check_resume(path, resume_step: int, expected=None, columns=None) -> tuple:
    """Make ``path`` hold the intact rows of steps ``<= resume_step``, once each.

    ``expected``: the steps the checkpoint says were written, ``columns`` the column names it
    recorded (``None``: no record). Returns ``(columns, steps, notes)``: the file's column
    names (``None`` before the header row), the steps of the rows kept, and what was found and
    done. Raises :class:`~dissipy.errors.InputError` when the header does not match
    ``columns`` (the file cannot be continued).
    """
    path = Path(path)
    label = path.name
    parts = path.read_bytes().decode("utf-8", errors="replace").split("\n")
    lines = [p + "\n" for p in parts[:-1]] + ([parts[-1]] if parts[-1] else [])
    keep, notes, names, steps = [], [], None, []
    seen = set()
    late, repeated, damaged, cut = [], [], [], False
    for number, line in enumerate(lines, 1):
        if names is None:
            if line.startswith("#") or not line.strip():
                keep.append(line)
                continue
            cells = [c.strip() for c in line.strip().split(",")]
            if not line.endswith("\n"):
                notes.append(f"{label}: its header row was cut mid-line; removed it (a new "
                             "one is written with the next row)")
                break
            if all(_is_number(c) for c in cells):
                raise InputError(f"{path}: line {number} should be the header row (the column "
                                 "names) but holds numbers; the file cannot be continued: move "
                                 f"it away (e.g. to {label}.old) and resume again to start a "
                                 f"new {label}")
            names = [c.partition(" [")[0] for c in cells]
            if columns is not None and names != list(columns):
                raise InputError(f"{path}: its header row is not that of this run's columns "
                                 f"(recorded in the checkpoint): {_difference(names, columns)}; "
                                 "it is another run's file or a damaged one: move it away (e.g. "
                                 f"to {label}.old) and resume again to start a new {label}")
            keep.append(line)
            continue
        if not line.strip():
            continue
        if not line.endswith("\n"):
            cut = True
            continue
        cells = line.strip().split(",")
        if len(cells) != len(names) or not all(_is_number(c) for c in cells):
            damaged.append(number)
            continue
        step = int(float(cells[0]))
        if step > resume_step:
            late.append(step)
        elif step in seen:
            repeated.append(step)
        else:
            keep.append(line)
            steps.append(step)
            seen.add(step)
    if keep != lines:
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text("".join(keep), encoding="utf-8")
        os.replace(tmp, path)
    if cut:
        notes.append(f"{label}: the last row was cut mid-line (a run killed while writing); "
                     "removed it")
    if damaged:
        notes.append(f"{label}: line(s) {describe_steps(damaged)} are not rows of "
                     f"{len(names)} numbers (damaged); removed them")
    notes += dropped_and_compared(label, "row", late, repeated, expected, steps,
                                  resume_step)
    return names, steps, notes


@register_writer
class ThermoWriter(Writer):
    """Write thermo rows (``[output.thermo]``, ``thermo.csv``).

    Parameters
    ----------
    path : path-like, optional
        Default ``thermo.csv`` in the directory given to :meth:`open`.
    units : UnitSystem, optional
        Values are converted from internal to these units.
    append_after : int, optional
        Continue an existing file: rows after this step are dropped first (resume); the
        same as ``open(resume_step=...)``.
    trigger : Trigger or int, optional
        When :meth:`Simulation.run <dissipy.Simulation.run>` writes a row (default every step).
    """

    name = "thermo"
    section = ThermoOutput
    filename = THERMO
    at_failure = True  # the failing step's row, for diagnosis

    def __init__(self, path=None, units=None, append_after: int | None = None, *,
                 trigger=None):
        super().__init__(path, units, trigger)
        self.resume_step = append_after
        self.columns = None
        self._file = None
        #: the steps of the rows in the file (:meth:`state_dict`)
        self.record = StepRecord()

    def open(self, directory=None, units=None, resume_step=None) -> None:
        """Create the file (its unit comment line), or continue it after ``resume_step``
        (checked against :attr:`saved_state`, see :func:`check_resume`; what was done goes
        to :attr:`notes`)."""
        super().open(directory, units, resume_step)
        units = self.units
        self.record = StepRecord()
        saved = self.saved_state or {}
        expected = saved_steps(saved)
        recorded = str(saved.get("attrs", {}).get("columns", "")) or None
        if resume_step is not None and self.path.exists():
            self.columns, steps, notes = check_resume(
                self.path, resume_step, expected, None if recorded is None
                else recorded.split(","))
            self.notes.extend(notes)
            self.record = StepRecord(steps)
            self._file = open(self.path, "a", encoding="utf-8")
        else:
            if resume_step is not None:
                self.note_missing(expected, resume_step, "rows", "recreated it")
            self._file = open(self.path, "w", encoding="utf-8")
            record = json.dumps(units.describe())
            self._file.write(f"# dissipy {__version__} thermo; units = {units.name}; {record}\n")
            self._file.flush()

    def write(self, sim) -> None:
        """Append one row of ``sim`` (or a :meth:`Simulation.thermo` dict, internal units)
        and flush."""
        self.ensure_open()
        row = sim if isinstance(sim, dict) else sim.thermo()
        if self.columns is None:
            self.columns = list(row)
            self._file.write(_header(self.columns, self.units) + "\n")
        cells = []
        for c in self.columns:
            x = row.get(c, float("nan"))
            dim = column_dimension(c)
            if isinstance(x, (int, np.integer)) and not isinstance(x, bool) and dim == "1":
                x = int(x)  # step and counts (DPDE rejected moves) stay integers
            else:
                x = self.units.from_internal(float(x), dim)
            cells.append(_format(x))
        self._file.write(",".join(cells) + "\n")
        self._file.flush()
        self.record.add(row.get("step", len(self.record)))

    def state_dict(self) -> dict:
        """The steps of the rows written and the column names (``attrs`` ``rows``,
        ``last_step``, ``columns``; ``arrays`` ``steps``), which a resumed run checks the file
        against."""
        state = self.record.state("rows")
        state["attrs"]["columns"] = ",".join(self.columns or [])
        return state

    def close(self) -> None:
        """Close the file."""
        if self._file is not None:
            self._file.close()
