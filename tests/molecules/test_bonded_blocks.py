"""The block-summed bonded kernel (:func:`dissipy.molecules.bonded.bonded_block_forces`), the
one a process and every MPI rank run: the forces are those of :func:`bond_forces` then
:func:`angle_forces` bit for bit (every site receives its terms in index order, bonds then
angles) whatever subset of the terms holding a site is evaluated; the energy and virial of
each block are the terms of its designated sites (a bond's first, an angle's central),
checked against the slow NumPy references; terms with a site not held are counted, not
evaluated.
"""

import numpy as np
import pytest

from dissipy.molecules.bonded import (ANGLE_COSINE, BOND_FENE, BOND_HARMONIC, NBONDED_PART,
                                      NSTATUS, NSTATUS_BLOCKS, ST_BAD, ST_FIRST, ST_MISSING,
                                      ST_MISSING_FIRST, angle_forces, angle_forces_reference,
                                      bond_forces, bond_forces_reference, bonded_block_forces)

from test_bonded import BOX, random_system  # noqa: E402 (tests/molecules helpers)

PERIODIC = np.ones(3, dtype=np.bool_)
BOND_STYLE = np.array([BOND_HARMONIC, BOND_FENE], np.int64)
BOND_COEFFS = np.array([[40.0, 1.0, 0.0, 0.0], [20.0, 2.0, 1.0, 0.8]])
ANGLE_STYLE = np.array([0, ANGLE_COSINE], np.int64)
ANGLE_COEFFS = np.array([[6.0, 1.9], [3.0, 0.0]])


def _system(seed):
    s = random_system(seed, n_mol=6, n_atoms=5)
    n = s["rows"].shape[0]
    rng = np.random.default_rng(seed + 100)
    s["row_block"] = rng.integers(0, 4, n).astype(np.int64)  # 4 blocks, rows in any order
    return s


def _run(s, bond_sel, angle_sel, row_block=None, row_of_tag=None, forces=None):
    forces = np.zeros_like(s["rows"]) if forces is None else forces
    parts = np.zeros((4, NBONDED_PART))
    status = np.zeros(NSTATUS_BLOCKS, np.int64)
    bonded_block_forces(s["rows"], BOX, PERIODIC,
                        s["row_of_tag"] if row_of_tag is None else row_of_tag, s["bonds"],
                        s["bond_type"], BOND_STYLE, BOND_COEFFS, np.asarray(bond_sel, np.int64),
                        s["angles"], s["angle_type"], ANGLE_STYLE, ANGLE_COEFFS,
                        np.asarray(angle_sel, np.int64),
                        s["row_block"] if row_block is None else row_block, forces, parts,
                        status)
    return forces, parts, status


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_forces_bit_identical_to_the_sequential_kernels(seed):
    s = _system(seed)
    base = np.random.default_rng(seed).normal(size=s["rows"].shape)  # (the pair forces)
    ref = base.copy()
    w = np.zeros(6)
    st = np.zeros(NSTATUS, np.int64)
    bond_forces(s["rows"], BOX, PERIODIC, s["row_of_tag"], s["bonds"], s["bond_type"],
                BOND_STYLE, BOND_COEFFS, ref, w, st)
    angle_forces(s["rows"], BOX, PERIODIC, s["row_of_tag"], s["angles"], s["angle_type"],
                 ANGLE_STYLE, ANGLE_COEFFS, ref, w)
    f, parts, status = _run(s, np.arange(len(s["bonds"])), np.arange(len(s["angles"])),
                            forces=base.copy())
    assert np.array_equal(f, ref)
    assert status[ST_BAD] == status[ST_MISSING] == 0
    # a rank's subset: the terms with a site in its rows; those rows get the same bits
    mine = np.zeros(s["rows"].shape[0], bool)
    mine[: mine.size // 3] = True  # rows it owns
    own_tag = mine[s["row_of_tag"]]
    bsel = np.flatnonzero(own_tag[s["bonds"]].any(axis=1))
    asel = np.flatnonzero(own_tag[s["angles"]].any(axis=1))
    f2, _, _ = _run(s, bsel, asel, forces=base.copy())
    assert np.array_equal(f2[mine], ref[mine])
    assert not np.array_equal(f2, ref)  # (the others miss terms: the subset is a subset)


def test_block_sums_of_the_designated_sites_match_the_references():
    s = _system(5)
    bonds, angles, rows, r = s["bonds"], s["angles"], s["rows"], s["row_of_tag"]
    _, parts, _ = _run(s, np.arange(len(bonds)), np.arange(len(angles)))
    want = np.zeros((4, NBONDED_PART))
    for m in range(len(bonds)):
        e, _, w = bond_forces_reference(rows, BOX, PERIODIC, r, bonds[m:m + 1],
                                        s["bond_type"][m:m + 1], BOND_STYLE, BOND_COEFFS)
        want[s["row_block"][r[bonds[m, 0]]]] += np.concatenate([[e], w])
    for m in range(len(angles)):
        e, _, w = angle_forces_reference(rows, BOX, PERIODIC, r, angles[m:m + 1],
                                         s["angle_type"][m:m + 1], ANGLE_STYLE, ANGLE_COEFFS)
        want[s["row_block"][r[angles[m, 1]]]] += np.concatenate([[e], w])
    assert np.all(np.abs(want[:, 0]) > 0)  # every block has terms
    np.testing.assert_allclose(parts, want, rtol=1e-10, atol=1e-10)
    # blocks this process does not own (-1) take no share; the forces are unchanged
    nb = s["row_block"].copy()
    nb[nb == 2] = -1
    f_all, _, _ = _run(s, np.arange(len(bonds)), np.arange(len(angles)))
    f, p2, _ = _run(s, np.arange(len(bonds)), np.arange(len(angles)), row_block=nb)
    assert np.array_equal(f, f_all)
    assert np.all(p2[2] == 0.0) and np.array_equal(p2[[0, 1, 3]], parts[[0, 1, 3]])


def test_a_site_not_held_is_counted_and_its_term_skipped():
    s = _system(3)
    r = s["row_of_tag"].copy()
    gone = int(s["bonds"][2, 1])  # a site of bond 2 and of some angles
    r[gone] = -1
    f, _, status = _run(s, np.arange(len(s["bonds"])), np.arange(len(s["angles"])),
                        row_of_tag=r)
    nb = int(np.count_nonzero((s["bonds"] == gone).any(axis=1)))
    na = int(np.count_nonzero((s["angles"] == gone).any(axis=1)))
    assert status[ST_MISSING] == nb + na
    assert status[ST_MISSING_FIRST] == int(np.flatnonzero((s["bonds"] == gone).any(axis=1))[0])
    assert np.all(np.isfinite(f))


def test_stretched_fene_counted_once_by_the_designated_site():
    s = _system(4)
    s["bond_type"][:] = 1
    s["bond_type"][3] = 1
    coeffs = BOND_COEFFS.copy()
    coeffs[1, 1] = 0.5  # R0 below every bond: all stretched
    parts = np.zeros((4, NBONDED_PART))
    status = np.zeros(NSTATUS_BLOCKS, np.int64)
    nb = len(s["bonds"])
    row_block = s["row_block"].copy()
    row_block[s["row_of_tag"][s["bonds"][0, 0]]] = -1  # bond 0's first site: another rank's
    bonded_block_forces(s["rows"], BOX, PERIODIC, s["row_of_tag"], s["bonds"], s["bond_type"],
                        BOND_STYLE, coeffs, np.arange(nb), s["angles"], s["angle_type"],
                        ANGLE_STYLE, ANGLE_COEFFS, np.zeros(0, np.int64), row_block,
                        np.zeros_like(s["rows"]), parts, status)
    first_sites = s["row_of_tag"][s["bonds"][:, 0]]
    assert status[ST_BAD] == int(np.count_nonzero(row_block[first_sites] >= 0))
    assert status[ST_FIRST] == int(np.flatnonzero(row_block[first_sites] >= 0)[0])
