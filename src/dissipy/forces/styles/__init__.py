"""Conservative pair styles, one file each (evaluator kernel + PairForce subclass): the registry.

:data:`MODULES` is the one list of the pair styles. Each module defines ``STYLE`` (its
:class:`~dissipy.forces.pair.PairForce` subclass, whose ``name`` is the input name and whose
``PARAMS`` declares its per-pair parameters) and ``evaluate(r, prm, tables) -> (U, F, d2U/dr2)``
(its kernel). A style's id (the integer the numba loop drivers dispatch on,
:mod:`dissipy.forces.dispatch`) is its position in :data:`MODULES`. The input schema, the
parameter validation, the unit conversion and the docs table all derive from ``STYLE``.
"""

from importlib import import_module

#: the pair styles, in style-id order (module names in this package)
MODULES = tuple(import_module(f".{name}", __name__) for name in (
    "soft",
    "lj",
    "exp6",
    "table",
))

#: input name -> PairForce subclass
STYLES = {m.STYLE.name: m.STYLE for m in MODULES}
#: input name -> style id
STYLE_IDS = {m.STYLE.name: i for i, m in enumerate(MODULES)}

assert len(STYLES) == len(MODULES), "two pair styles share a name"
for _name, _cls in STYLES.items():
    _cls.style_id = STYLE_IDS[_name]
