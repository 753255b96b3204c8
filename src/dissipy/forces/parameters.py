"""Per-type-pair parameters: a friendly mapping outside, dense symmetric arrays inside.

>>> p = TypePairParameters({"a": (positive_real, None), "r_cut": (positive_real, 1.0)}, "soft")
>>> p[("A", "B")] = {"a": 25.0}            # (B, A) is the same entry
>>> p[(["A", "B"], "C")] = {"a": 30.0}     # lists broadcast
>>> p.default = {"a": 25.0}                # used for every pair not set explicitly

``compile(type_names)`` checks that every pair is set (explicitly or through ``default``),
that every type named exists, and returns one dict of values per unordered pair.
"""

from itertools import product

import numpy as np

from ..errors import InputError

REQUIRED = object()


class TypePairParameters:
    """Mapping from unordered type pairs to validated parameter dicts.

    Parameters
    ----------
    spec : sequence of Param, or dict
        The declaration (:class:`dissipy.forces.declare.Param`), or ``name -> (check,
        default)``: ``check(field_name, value)`` converts or raises; ``default`` is the value
        used when omitted, or ``REQUIRED``/``None`` for a required one.
    owner : str
        Name of the owning force, used in error messages.
    """

    def __init__(self, spec, owner: str):
        if not isinstance(spec, dict):
            spec = {p.name: (p.check, p.default) for p in spec}
        self._spec = dict(spec)
        self._owner = owner
        self._values: dict[tuple, dict] = {}
        self._default: dict | None = None

    @staticmethod
    def _key(a: str, b: str) -> tuple:
        return tuple(sorted((str(a), str(b))))

    def _expand(self, key):
        if not (isinstance(key, tuple) and len(key) == 2):
            raise InputError(f"{self._owner}.params[{key!r}]: key must be a pair of type names, e.g. ('A', 'B')")
        firsts = [key[0]] if isinstance(key[0], str) else list(key[0])
        seconds = [key[1]] if isinstance(key[1], str) else list(key[1])
        return [self._key(a, b) for a, b in product(firsts, seconds)]

    def _validate(self, where: str, values: dict, pair: tuple | None = None) -> dict:
        """Checked values; an :class:`InputError` carries ``param`` (the parameter at fault,
        if one) and ``pair``."""
        if not isinstance(values, dict):
            raise InputError(f"{where}: expected a dict of parameters, got {values!r}", pair=pair)
        unknown = set(values) - set(self._spec)
        if unknown:
            raise InputError(f"{where}: unknown parameter(s) {sorted(unknown)}; "
                             f"valid: {sorted(self._spec)}", param=sorted(unknown)[0], pair=pair)
        out = {}
        for name, (check, default) in self._spec.items():
            if name in values:
                try:
                    out[name] = check(f"{where}.{name}", values[name])
                except InputError as exc:
                    exc.param = getattr(exc, "param", None) or name
                    exc.pair = getattr(exc, "pair", None) or pair
                    raise
            elif default is REQUIRED or default is None:
                raise InputError(f"{where}: missing required parameter {name!r}", param=name,
                                 pair=pair)
            else:
                out[name] = default
        return out

    def __setitem__(self, key, values):
        for k in self._expand(key):
            self._values[k] = self._validate(f"{self._owner}.params[{k!r}]", values, k)

    def __getitem__(self, key):
        (k,) = self._expand(key)
        if k in self._values:
            return dict(self._values[k])
        if self._default is not None:
            return dict(self._default)
        raise KeyError(k)

    @property
    def default(self):
        """Parameters used for every pair not set explicitly (``None``: no default)."""
        return self._default

    @default.setter
    def default(self, values):
        self._default = None if values is None else self._validate(f"{self._owner}.params.default", values)

    def items(self):
        """Explicitly set ``(pair, values)`` items."""
        return self._values.items()

    def compile(self, type_names) -> dict:
        """Values for every unordered pair of ``type_names``; error for unset or unknown types."""
        names = list(type_names)
        for (a, b) in self._values:
            for t in (a, b):
                if t not in names:
                    raise InputError(f"{self._owner}.params[{(a, b)!r}]: unknown particle type {t!r}; "
                                     f"known types: {names}", pair=(a, b))
        out = {}
        missing = []
        for i, a in enumerate(names):
            for b in names[i:]:
                k = self._key(a, b)
                if k in self._values:
                    out[k] = self._values[k]
                elif self._default is not None:
                    out[k] = self._default
                else:
                    missing.append(k)
        if missing:
            raise InputError(f"{self._owner}: parameters not set for type pair(s) {missing}; "
                             f"set {self._owner}.params[{missing[0]!r}] = {{...}} or a default",
                             pair=missing[0])
        return out

    def dense(self, type_names, width: int, pack) -> np.ndarray:
        """Dense symmetric ``(nt, nt, width)`` array: ``pack(values, where)`` gives each row.

        The one place where the friendly mapping becomes the kernels' arrays (LAMMPS
        ``init_one``): every unordered pair is set (or refused by :meth:`compile`) and
        ``[a, b]`` and ``[b, a]`` hold the same row.
        """
        names = list(type_names)
        out = np.zeros((len(names), len(names), width))
        for (a, b), values in self.compile(names).items():
            i, j = names.index(a), names.index(b)
            try:
                out[i, j] = out[j, i] = pack(values, f"{self._owner}.params[{(a, b)!r}]")
            except InputError as exc:
                exc.pair = getattr(exc, "pair", None) or (a, b)
                raise
        return out

    def to_dict(self) -> dict:
        """Plain data (for input echo and checkpoints)."""
        d = {f"{a}-{b}": dict(v) for (a, b), v in self._values.items()}
        if self._default is not None:
            d["default"] = dict(self._default)
        return d
