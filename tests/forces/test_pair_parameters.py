"""Tests of the per-type-pair parameter mapping and of each style's input validation.

The invalid-parameter cases are one table of ``(style, params, expected message fragment)``,
in the spirit of HOOMD's ``_invalid_params``: every entry must raise
:class:`dissipy.errors.InputError` whose message contains the fragment (the field and value).
"""

import numpy as np
import pytest

from dissipy.errors import InputError
from dissipy.forces.pair import pair_style, pair_styles
from dissipy.forces.styles.exp6 import Exp6
from dissipy.forces.styles.lj import LennardJones
from dissipy.forces.styles.soft import SoftRepulsion
from dissipy.forces.styles.table import TabulatedPair

STYLES = {"soft": SoftRepulsion, "lj": LennardJones, "exp6": Exp6, "table": TabulatedPair}


def test_registry_names_and_ids():
    assert {"soft", "lj", "exp6", "table"} <= set(pair_styles())
    for name, cls in STYLES.items():
        assert pair_style(name) is cls
    assert [STYLES[n].style_id for n in ("soft", "lj", "exp6", "table")] == [0, 1, 2, 3]
    with pytest.raises(InputError, match="unknown pair style 'nope'"):
        pair_style("nope")


# --------------------------------------------------------------------------- mapping
def test_symmetry():
    f = SoftRepulsion()
    f.params[("A", "B")] = dict(a=30.0)
    assert f.params[("B", "A")] == f.params[("A", "B")] == dict(a=30.0, r_cut=1.0)
    f.params[("B", "A")] = dict(a=40.0, r_cut=0.9)      # the same entry, overwritten
    assert f.params[("A", "B")]["a"] == 40.0
    f.params[("A", "A")] = dict(a=25.0)
    f.params[("B", "B")] = dict(a=26.0)
    prm = f.compile(["A", "B"])
    np.testing.assert_array_equal(prm[0, 1], prm[1, 0])
    assert prm[0, 1, 0] == 0.9 and prm[0, 1, 1] == 40.0
    assert prm[0, 0, 1] == 25.0 and prm[1, 1, 1] == 26.0


def test_list_broadcasting():
    f = SoftRepulsion()
    f.params[(["A", "B"], "C")] = dict(a=30.0)
    f.params[(["A", "B"], ["A", "B"])] = dict(a=25.0)
    f.params[("C", "C")] = dict(a=20.0)
    for pair in [("A", "C"), ("C", "B")]:
        assert f.params[pair]["a"] == 30.0
    for pair in [("A", "A"), ("A", "B"), ("B", "A"), ("B", "B")]:
        assert f.params[pair]["a"] == 25.0
    prm = f.compile(["A", "B", "C"])
    np.testing.assert_array_equal(prm[:, :, 1], [[25, 25, 30], [25, 25, 30], [30, 30, 20]])


def test_default_used_for_unset_pairs_only():
    f = LennardJones()
    f.params.default = dict(epsilon=1.0, sigma=1.0)
    f.params[("A", "B")] = dict(epsilon=2.0, sigma=1.0)
    assert f.params[("B", "B")]["epsilon"] == 1.0
    prm = f.compile(["A", "B"])
    assert prm[0, 0, 1] == prm[1, 1, 1] == 1.0 and prm[0, 1, 1] == 2.0
    f.params.default = None
    with pytest.raises(KeyError):
        f.params[("A", "A")]


def test_unset_pair_error_names_the_pair():
    f = SoftRepulsion()
    f.params[("A", "A")] = dict(a=25.0)
    with pytest.raises(InputError, match=r"not set for type pair\(s\) \[\('A', 'B'\), \('B', 'B'\)\]"):
        f.compile(["A", "B"])


def test_unknown_type_error():
    f = SoftRepulsion()
    f.params[("A", "Z")] = dict(a=25.0)
    f.params.default = dict(a=25.0)
    with pytest.raises(InputError, match=r"unknown particle type 'Z'; known types: \['A', 'B'\]"):
        f.compile(["A", "B"])


def test_unknown_parameter_name_error():
    f = SoftRepulsion()
    with pytest.raises(InputError, match=r"unknown parameter\(s\) \['gamma'\]; valid: \['a', 'r_cut'\]"):
        f.params[("A", "A")] = dict(a=25.0, gamma=4.5)


def test_bad_key_and_non_dict_values():
    f = SoftRepulsion()
    with pytest.raises(InputError, match="key must be a pair of type names"):
        f.params["A"] = dict(a=1.0)
    with pytest.raises(InputError, match="expected a dict of parameters"):
        f.params[("A", "A")] = 25.0


def test_negative_soft_a_rejected_and_state_unchanged():
    f = SoftRepulsion()
    f.params[("A", "A")] = dict(a=25.0)
    with pytest.raises(InputError, match=r"SoftRepulsion.params\[\('A', 'A'\)\].a = -1.0: must be >= 0"):
        f.params[("A", "A")] = dict(a=-1.0)
    assert f.params[("A", "A")]["a"] == 25.0


def test_plain_data_roundtrip_of_table_arrays():
    f = TabulatedPair()
    r = np.linspace(1.0, 2.0, 5)
    f.params[("A", "A")] = dict(r=r, U=-r)
    d = f.to_dict()
    assert d["style"] == "table"
    assert d["params"]["A-A"]["r"] == tuple(r.tolist()) and d["params"]["A-A"]["F"] == ()


# --------------------------------------------------------------------------- invalid params
R5 = np.linspace(1.0, 2.0, 5)
U5 = (2.0 - R5) ** 2
GOOD = {
    "soft": dict(a=25.0),
    "lj": dict(epsilon=1.0, sigma=1.0),
    "exp6": dict(epsilon=1.0, alpha=13.0, r_m=1.0),
    "table": dict(r=R5, U=U5),
}

_invalid_params = [
    # (style, changes to GOOD[style], expected message fragment)
    ("soft", dict(a=-1.0), ".a = -1.0: must be >= 0"),
    ("soft", dict(a="x"), ".a = 'x': expected a real number"),
    ("soft", dict(a=np.nan), ".a = nan: expected a finite real number"),
    ("soft", dict(r_cut=0.0), ".r_cut = 0.0: must be > 0"),
    ("soft", dict(a=None), "missing required parameter 'a'"),
    ("lj", dict(epsilon=-2.0), ".epsilon = -2.0: must be >= 0"),
    ("lj", dict(sigma=0.0), ".sigma = 0.0: must be > 0"),
    ("lj", dict(r_cut=-1.5), ".r_cut = -1.5: must be > 0"),
    ("lj", dict(sigma=None), "missing required parameter 'sigma'"),
    ("exp6", dict(alpha=6.5), ".alpha = 6.5: must be > 7"),
    ("exp6", dict(alpha=np.inf), ".alpha = inf: expected a finite real number"),
    ("exp6", dict(epsilon=-1.0), ".epsilon = -1.0: must be >= 0"),
    ("exp6", dict(r_m=-1.0), ".r_m = -1.0: must be > 0"),
    ("exp6", dict(shift="yes"), ".shift = 'yes': expected True or False"),
    ("exp6", dict(r_inner=0.1), ".r_inner = 0.1: must lie in [r_max, r_m]"),
    ("exp6", dict(r_inner=1.2), ".r_inner = 1.2: must lie in [r_max, r_m]"),
    ("exp6", dict(r_cut=0.2), ".r_cut = 0.2: must be > r_inner"),
    ("exp6", dict(inner_stiffness=0.0), ".inner_stiffness = 0.0: must be > 0"),
    ("exp6", dict(r_m=None), "missing required parameter 'r_m'"),
    ("table", dict(r=[1.0, 1.5, 1.4, 2.0, 2.5]), "r: must be strictly increasing, but r[1] = 1.5 and r[2] = 1.4"),
    ("table", dict(r=[1.0, 1.5, 1.5, 2.0, 2.5]), "r: must be strictly increasing"),
    ("table", dict(U=[1.0, np.nan, 0.5, 0.2, 0.0]), ".U[1] = nan: expected finite real numbers"),
    ("table", dict(F=[1.0, 1.0, np.inf, 1.0, 1.0]), ".F[2] = inf: expected finite real numbers"),
    ("table", dict(r=[1.0, 2.0, 3.0], U=[1.0, 0.5, 0.0]), ".r: 3 point(s), too few; need at least 4"),
    ("table", dict(r_cut=2.5), ".r_cut = 2.5: beyond the table, whose last r is 2.0"),
    ("table", dict(r_cut=0.5), ".r_cut = 0.5: must be > the first tabulated r = 1.0"),
    ("table", dict(U=U5[:4]), ".U: has 4 values but r has 5"),
    ("table", dict(r=np.ones((5, 2))), ".r: expected a 1-D array, got shape (5, 2)"),
    ("table", dict(r=None, U=None), "missing 'r': give arrays r and U"),
    ("table", dict(file="t.table"), "give either arrays r, U [, F] or file and keyword, not both"),
    ("table", dict(r=None, U=None, file="t.table"), "'keyword' is required with a table file"),
    ("table", dict(r=None, U=None, file="/nonexistent/t.table", keyword="X"),
     "table file '/nonexistent/t.table': cannot be read"),
    ("table", dict(npoints=2), ".npoints = 2: must be >= 4"),
]


@pytest.mark.parametrize("style, changes, fragment", _invalid_params,
                         ids=[f"{s}-{'-'.join(c)}-{i}" for i, (s, c, _) in enumerate(_invalid_params)])
def test_invalid_params(style, changes, fragment):
    # a change to None removes that key; errors may come at assignment or at compile
    params = {k: x for k, x in {**GOOD[style], **changes}.items() if x is not None}
    f = STYLES[style]()
    f.params.default = GOOD[style]
    with pytest.raises(InputError) as exc:
        f.params[("A", "B")] = params
        f.compile(["A", "B"])
    msg = str(exc.value)
    assert fragment in msg
    assert f"{type(f).__name__}.params[('A', 'B')]" in msg


@pytest.mark.parametrize("style", list(GOOD))
def test_good_params_compile(style):
    f = STYLES[style]()
    f.params.default = GOOD[style]
    prm = f.compile(["A", "B"])
    assert prm.shape == (2, 2, 8) and np.all(np.isfinite(prm)) and np.all(prm[:, :, 0] > 0)
    assert f.tables().ndim == 3


def test_table_file_errors_name_the_file(tmp_path):
    path = tmp_path / "pot.table"
    path.write_text("# no sections\nFOO\nN 4 R 1.0 2.0\n\n1 1.0 3 0\n2 1.3 2 0\n3 1.7 1 0\n4 2.0 0 0\n")
    f = TabulatedPair()
    with pytest.raises(InputError, match=r"params\[\('A', 'A'\)\]: table file '.*pot\.table': "
                                         r"keyword 'BAR' not found; sections in the file: \['FOO'\]"):
        f.params[("A", "A")] = dict(file=str(path), keyword="BAR")
    # as in LAMMPS, "R rlo rhi" overrides the r column (1.3, 1.7 instead of 4/3, 5/3): warned
    with pytest.warns(UserWarning, match="r values in the file differ"):
        f.params[("A", "A")] = dict(file=path, keyword="FOO", r_cut=1.8)
    with pytest.warns(UserWarning, match="r values in the file differ"):
        prm = f.compile(["A"])
    assert prm[0, 0, 0] == 1.8 and prm[0, 0, 4] == 4 and prm[0, 0, 3] == pytest.approx(1 / 3)
    path.write_text("FOO\nN 4 BITMAP\n")
    with pytest.raises(InputError, match=r"pot\.table', line 2: BITMAP tables are not supported"):
        f.params[("A", "A")] = dict(file=str(path), keyword="FOO")
