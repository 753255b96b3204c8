"""Per-pair parameters declared once: :class:`Param`, and what is derived from a declaration.

A pair style or thermostat lists its per-type-pair parameters as a tuple of :class:`Param`
(name, check, unit kind, default, doc) and its kernel row as a tuple of column names
(:func:`layout`). From these one declaration come

* the validation of :class:`~dissipy.forces.parameters.TypePairParameters` (:func:`spec`),
* the column of each value in the packed kernel row (:func:`layout`, :func:`pack_row`;
  the kernels read the module constants defined from it),
* the unit kind used by :mod:`dissipy.config.build` to convert input values (:func:`kinds`),
* the input schema's per-pair fields (:func:`dissipy.config.schema.pair_model`),
* the Markdown tables of ``docs/input.md`` (:func:`markdown_table`; a test keeps the docs
  in step).

Unit kinds: a dimension understood by :mod:`dissipy.units` (a real number in those
units, ``"1"`` for a pure number), ``"sqrt(<dimension>)"``, ``"<dimension>[]"`` (an array of
them), ``"bool"``, ``"int"``, ``"str"`` or ``"path"`` (a file, relative to the input file).
"""

from dataclasses import dataclass
from typing import Callable

import numpy as np

#: default of a required parameter
REQUIRED = None


@dataclass(frozen=True)
class Param:
    """One per-pair parameter.

    Parameters
    ----------
    name : str
        Key, the same in Python (``params[("A", "B")] = {name: ...}``) and in input files.
    check : callable
        ``check(field_name, value) -> converted value``; raises :class:`~dissipy.InputError`.
    unit : str
        Unit kind (module docstring).
    default : object
        Value used when omitted; ``REQUIRED`` (None) for a required parameter.
    doc : str
        One line for the docs table.
    type_doc : str
        The "Type" column of the docs table (e.g. ``"number ≥ 0"``).
    default_doc : str
        The "Default" column, when ``default`` is a sentinel (e.g. ``"2.5 σ"``).
    """

    name: str
    check: Callable
    unit: str
    default: object = REQUIRED
    doc: str = ""
    type_doc: str = "number"
    default_doc: str = ""

    @property
    def required(self) -> bool:
        """Whether the parameter must be given."""
        return self.default is REQUIRED


def spec(params) -> dict:
    """``name -> (check, default)`` (the form :class:`TypePairParameters` takes)."""
    return {p.name: (p.check, p.default) for p in params}


def kinds(params) -> dict:
    """``name -> unit kind``."""
    return {p.name: p.unit for p in params}


def layout(columns) -> dict:
    """``column name -> index`` of a kernel row, in declaration order."""
    out = {name: i for i, name in enumerate(columns)}
    assert len(out) == len(columns), f"duplicate column in {columns}"
    return out


def indices(columns, *names) -> tuple:
    """Indices of ``names`` in the row ``columns`` (to define the kernels' constants)."""
    lay = layout(columns)
    return tuple(lay[n] for n in names)


def pack_row(columns, width: int, values: dict, derived: dict | None = None) -> np.ndarray:
    """A row of ``width`` floats: each column takes ``derived[name]``, else ``values[name]``."""
    row = np.zeros(width)
    derived = derived or {}
    for i, name in enumerate(columns):
        row[i] = derived[name] if name in derived else values[name]
    return row


# ---------------------------------------------------------------------------------- docs
_UNIT_TEXT = {"1": "", "bool": "", "int": "", "str": "", "path": ""}


def unit_text(unit: str) -> str:
    """The unit kind as written in the docs (``energy/length^2`` -> ``energy/length²``)."""
    if unit in _UNIT_TEXT:
        return _UNIT_TEXT[unit]
    text = unit[:-2] if unit.endswith("[]") else unit
    if text.startswith("sqrt(") and text.endswith(")"):
        text = "√(" + text[5:-1].replace("*", "·") + ")"
    return text.replace("^2", "²").replace("^3", "³")


def default_text(p: Param) -> str:
    """The "Default" column of ``p``."""
    if p.default_doc:
        return p.default_doc
    if p.required:
        return "required"
    if isinstance(p.default, bool):
        return f"`{str(p.default).lower()}`"
    if isinstance(p.default, float) and p.default.is_integer():
        return str(int(p.default))
    return f"`{p.default!r}`" if isinstance(p.default, str) else str(p.default)


def markdown_rows(params, first: str | None = None) -> list:
    """Table rows ``| key | type | default | units | meaning |`` (``first``: an extra first
    column, filled on the first row only)."""
    rows = []
    for k, p in enumerate(params):
        cells = [f"`{p.name}`", p.type_doc, default_text(p), unit_text(p.unit), p.doc]
        if first is not None:
            cells.insert(0, first if k == 0 else "")
        rows.append("| " + " | ".join(cells) + " |")
    return rows


def markdown_table(params, with_types: bool = True) -> str:
    """The Markdown table of ``params`` (``with_types``: a first ``types`` row)."""
    lines = ["| Key | Type | Default | Units | Meaning |", "| --- | --- | --- | --- | --- |"]
    if with_types:
        lines.append("| `types` | type pair | required | | |")
    return "\n".join(lines + markdown_rows(params))


def pair_styles_table(classes) -> str:
    """One table of every pair style's parameters (first column: the style)."""
    lines = ["| Style | Key | Type | Default | Units | Meaning |",
             "| --- | --- | --- | --- | --- | --- |",
             "| all | `types` | type pair | required | | |"]
    for cls in classes:
        title = f"`{cls.name}`" + (f" — {cls.summary}" if getattr(cls, "summary", "") else "")
        lines += markdown_rows(cls.PARAMS, first=title)
    return "\n".join(lines)


__all__ = ["Param", "REQUIRED", "spec", "kinds", "layout", "indices", "pack_row",
           "markdown_table", "pair_styles_table"]


# ------------------------------------------------------------------------- docs/input.md
def docs_tables() -> dict:
    """The generated tables of ``docs/input.md``, by marker name."""
    # lazy: deferred: the style modules import this one (they declare their parameters with it)
    from .dpde_thermostat import DPDEThermostat
    from .styles import STYLES
    from .thermostat import DPDThermostat

    return {"pair": pair_styles_table(STYLES.values()),
            "thermostat": markdown_table(DPDThermostat.PARAMS),
            "dpde_thermostat": markdown_table(DPDEThermostat.PARAMS)}


def update_docs(text: str) -> str:
    """``text`` with each ``<!-- params:NAME -->`` ... ``<!-- /params:NAME -->`` block
    replaced by the generated table ``NAME``."""
    for name, table in docs_tables().items():
        start, end = f"<!-- params:{name} -->", f"<!-- /params:{name} -->"
        i, j = text.index(start) + len(start), text.index(end)
        text = text[:i] + "\n" + table + "\n" + text[j:]
    return text


if __name__ == "__main__":  # python -m dissipy.forces.declare docs/input.md
    import sys

    path = sys.argv[1]
    with open(path, encoding="utf-8") as f:
        old = f.read()
    new = update_docs(old)
    if new != old:
        with open(path, "w", encoding="utf-8") as f:
            f.write(new)
    print(f"{path}: {'updated' if new != old else 'up to date'}")
