"""Float64 checkpoints (HDF5): everything needed to continue a run exactly.

Layout of ``checkpoint.h5`` (format ``"dissipy-checkpoint"``, version 2): a header in the
HDF5 user block (see Checksums below; h5py and HDF5 tools skip it), then the HDF5 file::

    /                 attrs: format, version, dissipy_version, step, noise_step, seed, units,
                             type_names (JSON), box (JSON), integrator (JSON), threads,
                             input (the resolved input file, TOML), created,
                             checksum_parts (JSON), checksum ("sha256:<hex>")
    /state/<field>    every field of dissipy.state.fields.FIELDS on the state whose
                      ``checkpoint`` flag is set, in the current row order (internal units)
    /neighbor         reference (N, 3): positions of the last list build; attrs capacity, builds
    /simulation       virial (2, 6); attrs potential_energy, virial_has_thermostat
    /integrator       arrays of ``integrator.state_dict()`` where an integrator has one
    /extra/<name>     writer state (e.g. the g(r) accumulator), arrays and attrs
    /topology         bonded molecules only: bonds (M, 2), angles (K, 3) as tags; attrs
                      bond_types, angle_types (JSON lists, one name per entry)

The DPD integrators of :mod:`dissipy.dynamics` keep nothing between steps except
``state.forces`` (Groot–Warren's predicted velocities are scratch, rewritten before use), so
with the state, the step, the seed (the noise is keyed on seed and step) and the list this is
the whole dynamical state. The DPDE integrators (:mod:`dissipy.dynamics.dpde`) also carry

* ``state.internal_energy`` (and, for ``dpde_verlet``, ``state.internal_energy_rate``, the
  ``d eps/dt`` of the last force evaluation): state fields, saved under ``/state``;
* their pair-move counters (rejected and would-be-negative moves, cumulative), the reference
  total energy ``E_0`` of step 0 (for ``E_drift``) and the projection sums: the arrays of
  ``integrator.state_dict()`` (``counters``, ``energy_reference``, ``projection``), saved
  under ``/integrator`` and given back by ``integrator.load_state_dict`` after the state is
  restored (so the ``E_0`` a resumed simulation computes when it is built is replaced by the
  saved one).

A run with bonded molecules rebuilds its topology from the input when it resumes (the
bonds of a ``method = "molecules"`` fill depend on the templates only, those of a file fill
are read again); ``/topology`` records them so that a checkpoint used as a file fill
(:func:`read_checkpoint_topology`) keeps its molecules. Their compiled parameters and state
laws are rebuilt from the saved input; the per-step
scratch arrays (the SER work arrays) are rewritten before use.

Checksums (version 2). Two, so that a damaged file is recognised whatever h5py makes of it:

* the header, the first 4096 bytes (more when needed: a power of 2): the line
  ``dissipy-checkpoint sha256:<hex>`` holding the SHA-256 of the rest of the file (the
  remainder of the header included), then the JSON ``{"size": <bytes of the file>,
  "datasets": {path: [byte offset, byte count, SHA-256 of those bytes]}}`` and zero padding.
  :func:`read_checkpoint` checks this digest before h5py opens the file, because HDF5 may
  crash (a segmentation fault) on damaged metadata, and names the datasets whose bytes
  differ, or says the file was truncated, from the table;
* the ``checksum`` attributes, over the content as h5py reads it back (so they stay valid
  for a file repacked without its header): every group (its path), every dataset (path,
  dtype string, shape and raw bytes in C order) and every attribute of every group and
  dataset, the root included (object path, name and a canonical form of the value: dtype
  string, shape and bytes of an array, UTF-8 of a string), except ``checksum_parts`` and
  ``checksum`` themselves, each has a SHA-256 digest; ``checksum_parts`` is the JSON
  ``{part: hex digest}`` (sorted keys; parts are named ``/state/positions``, ``/state/``
  for a group and ``/neighbor@capacity`` for an attribute) and ``checksum`` is
  ``"sha256:"`` and the digest of that JSON text. They name the attribute that differs.

A file that differs, that h5py cannot open or whose structure is broken raises
:class:`DamagedCheckpointError` (an :class:`~dissipy.errors.InputError`); so does a state that
makes no sense (positions, velocities or masses not finite, inconsistent shapes, type ids
outside the type names, a negative step). Version-1 files (no checksum) are still read,
unverified (:attr:`Checkpoint.verified` is False); h5py parses them unchecked, as before.

Writing. The whole file is built in memory (h5py on an :class:`io.BytesIO`), closed, its header
filled in, and only then written with plain :func:`os.write` calls to ``<name>.tmp``, synced
(:func:`os.fsync`), renamed over the old file (:func:`os.replace`) and the directory synced.
So h5py never touches the disk, a checkpoint on disk is always complete, and a failed write
(a full disk, a quota, an I/O error) removes the ``.tmp``, leaves the previous checkpoint as it
was and raises a plain :class:`OSError` with its ``errno`` and ``filename``.
"""

import errno
import hashlib
import io
import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from .. import __version__
from ..errors import InputError
from ..state.box import Box
from ..state.fields import FIELDS
from ..state.fill_rows import velocities_of_masses
from ..state.readers import type_ids
from ..state.state import State

FORMAT = "dissipy-checkpoint"
VERSION = 2
#: root attributes that hold the checksum (left out of what it covers)
CHECKSUM_ATTRS = ("checksum", "checksum_parts")
#: first line of the HDF5 user block, before the hex SHA-256 of the rest of the file
HEADER_MAGIC = b"dissipy-checkpoint sha256:"
HEADER_LINE = len(HEADER_MAGIC) + 64 + 1  # magic, digest, newline
HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
USERBLOCK = 4096  # HDF5 user block (a power of 2 >= 512), larger when the table needs it


class DamagedCheckpointError(InputError):
    """A checkpoint file that is damaged (changed after it was written) or not a checkpoint.

    Raised by :func:`read_checkpoint` when the checksum does not match, when h5py cannot open
    the file or its structure is broken, or when the saved state makes no sense. ``parts``
    lists the parts of the file found to differ (module docstring), where that can be told.
    """

    def __init__(self, message: str = "", *, parts: tuple = (), **kw):
        super().__init__(message, **kw)
        self.parts = tuple(parts)


@dataclass
class Checkpoint:
    """Contents of a checkpoint file (see the module docstring).

    ``verified`` is True when the file carried a checksum and it matched; False for a
    version-1 file (written by an older dissipy, without a checksum).
    """
    step: int
    noise_step: int
    seed: int
    units: str
    type_names: list
    box: Box
    fields: dict
    reference: np.ndarray
    capacity: int
    input_text: str
    potential_energy: float = 0.0
    virial: np.ndarray = field(default_factory=lambda: np.zeros((2, 6)))
    virial_has_thermostat: bool = False
    integrator: dict = field(default_factory=dict)
    integrator_state: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)
    #: bonds, bond_types, angles, angle_types of a run with bonded molecules ({} otherwise)
    topology: dict = field(default_factory=dict)
    threads: int = 0
    version: int = VERSION
    verified: bool = False
    #: the file read (where :class:`CheckpointRows` reads the rows left on disk)
    path: str = ""

    def state(self) -> State:
        """A new :class:`State` holding the saved fields (rows in the saved order)."""
        f = {k: v.copy() for k, v in self.fields.items()}
        core = {k: f.pop(k) for k in ("positions", "velocities", "masses", "typeid")}
        return State(core["positions"], core["velocities"], core["masses"], core["typeid"],
                     self.type_names, **f)


# ------------------------------------------------------------------------------- checksum
def _canonical(value) -> bytes:
    """Bytes standing for an attribute or dataset value (dtype, shape and data)."""
    if isinstance(value, str):
        return b"str\0" + value.encode("utf-8", "surrogatepass")
    if isinstance(value, bytes):
        return b"bytes\0" + value
    a = np.asarray(value)
    if a.dtype.kind == "O":  # variable-length strings: no raw buffer to hash
        data = repr(a.tolist()).encode("utf-8", "surrogatepass")
    else:
        data = np.ascontiguousarray(a).tobytes()
    return b"\0".join([b"array", a.dtype.str.encode(), repr(a.shape).encode(), data])


def _digest(*chunks: bytes) -> str:
    h = hashlib.sha256()
    for c in chunks:
        h.update(len(c).to_bytes(8, "little"))
        h.update(c)
    return h.hexdigest()


#: rows read at a time from a per-particle dataset when the particles are not read whole
ROWS_CHUNK = 1 << 16


class RowsOnDisk:
    """A per-particle dataset of a checkpoint left on disk (``read_checkpoint(path,
    particles=False)``): its shape and dtype, and what one pass over it in chunks of
    :data:`ROWS_CHUNK` rows found: the checksum part's digest (the bytes
    :func:`_canonical` would hash, streamed), the count of values that are not finite
    (floats) and the range of the values (integers)."""

    def __init__(self, path: str, dset):
        self.path = path
        self.shape, self.dtype = tuple(dset.shape), np.dtype(dset.dtype)
        self.nonfinite, self.min, self.max = 0, None, None
        head = b"\0".join([b"array", self.dtype.str.encode(), repr(self.shape).encode(), b""])
        body = int(np.prod(self.shape, dtype=np.int64)) * self.dtype.itemsize
        h = hashlib.sha256()
        for c in (b"dataset", path.encode()):
            h.update(len(c).to_bytes(8, "little"))
            h.update(c)
        h.update((len(head) + body).to_bytes(8, "little"))
        h.update(head)
        n = self.shape[0] if self.shape else 0
        for lo in range(0, n, ROWS_CHUNK):
            a = np.ascontiguousarray(dset[lo:lo + ROWS_CHUNK])
            h.update(a.tobytes())
            if a.dtype.kind == "f":
                self.nonfinite += int((~np.isfinite(a)).sum())
            elif a.size and a.dtype.kind in "iu":
                lo_v, hi_v = int(a.min()), int(a.max())
                self.min = lo_v if self.min is None else min(self.min, lo_v)
                self.max = hi_v if self.max is None else max(self.max, hi_v)
        self.digest = h.hexdigest()


def _per_particle(path: str) -> bool:
    """Whether the dataset at ``path`` holds one row per particle (a state field or the
    list's reference positions): left on disk by ``read_checkpoint(particles=False)``."""
    return path.startswith("/state/") or path == "/neighbor/reference"


def _read_tree(f, particles: bool = True):
    """``(groups, datasets, attrs)`` of an open h5py file: every object, as read back.

    ``groups`` is a list of group paths (ending in ``/``), ``datasets`` maps a path to its
    array and ``attrs`` maps an object path to its ``{name: value}``. ``particles`` False:
    the per-particle datasets are read in chunks and left on disk (:class:`RowsOnDisk`).
    """
    groups, datasets, attrs = ["/"], {}, {"/": {k: f.attrs[k] for k in f.attrs}}

    def visit(name, obj):
        path = "/" + name
        if isinstance(obj, h5py.Dataset):
            datasets[path] = (obj[()] if particles or not _per_particle(path)
                              else RowsOnDisk(path, obj))
        elif isinstance(obj, h5py.Group):
            groups.append(path + "/")
        else:  # pragma: no cover - h5py visits groups and datasets only
            raise TypeError(f"unexpected HDF5 object {path}")
        attrs[path] = {k: obj.attrs[k] for k in obj.attrs}

    f.visititems(visit)
    return groups, datasets, attrs


def _parts(groups, datasets, attrs) -> dict:
    """``{part: hex digest}`` of everything the checksum covers (module docstring)."""
    parts = {}
    for g in groups:
        parts[g] = _digest(b"group", g.encode())
    for path, a in datasets.items():
        if isinstance(a, RowsOnDisk):
            parts[path] = a.digest
            continue
        a = np.asarray(a)
        parts[path] = _digest(b"dataset", path.encode(), _canonical(a))
    for path, values in attrs.items():
        for name, v in values.items():
            if path == "/" and name in CHECKSUM_ATTRS:
                continue
            key = f"{path}@{name}"
            parts[key] = _digest(b"attribute", key.encode(), _canonical(v))
    return dict(sorted(parts.items()))


def _checksum(parts_json: str) -> str:
    return "sha256:" + hashlib.sha256(parts_json.encode()).hexdigest()


def _describe(part: str) -> str:
    if "@" in part:
        obj, name = part.rsplit("@", 1)
        return f"the attribute {name!r} of {obj}"
    return f"the group {part}" if part.endswith("/") else f"the dataset {part}"


# --------------------------------------------------------------------------------- writing
def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _write_bytes(path: Path, data) -> None:
    """Write ``data`` (bytes-like) to a new ``path`` with plain system calls, then fsync."""
    view = memoryview(data).cast("B")
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | getattr(os, "O_CLOEXEC", 0),
                 0o666)
    try:
        done = 0
        while done < len(view):
            n = os.write(fd, view[done:])
            if n <= 0:
                raise OSError(errno.EIO, "write() wrote nothing", str(path))
            done += n
        os.fsync(fd)
    finally:
        os.close(fd)


def write_checkpoint(path, sim, input_text: str, units: str, extra: dict | None = None) -> Path:
    """Write ``sim`` to ``path`` atomically (built in memory, one plain write, then rename).

    Parameters
    ----------
    path : path-like
    sim : Simulation
    input_text : str
        The resolved input (TOML) the run was built from.
    units : str
        The unit system of the input.
    extra : dict, optional
        ``{name: {"arrays": {...}, "attrs": {...}}}`` of writer state.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    OSError
        The file could not be written (``errno`` e.g. ENOSPC, EDQUOT, EIO; ``filename`` the
        file that failed). The ``.tmp`` file is removed and the previous checkpoint at
        ``path`` is left as it was.
    """
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    image = _build(sim, input_text, units, extra)  # nothing touches the disk until here
    try:
        try:
            _write_bytes(tmp, image.getbuffer())
            os.replace(tmp, path)
        except OSError as exc:
            if exc.errno is None or exc.filename is not None:
                raise
            raise OSError(exc.errno, exc.strerror, str(tmp)) from exc
    except BaseException:
        try:
            tmp.unlink(missing_ok=True)
        except OSError:
            pass
        raise
    _fsync_dir(path.parent)
    return path


def _build(sim, input_text, units, extra) -> io.BytesIO:
    """The checkpoint of ``sim`` as a file image in memory: header, then HDF5 (module doc)."""
    userblock = USERBLOCK
    while True:
        image = _hdf5_image(sim, input_text, units, extra, userblock)
        if _fill_header(image, userblock):
            return image
        userblock *= 4  # the table of datasets did not fit: rare (hundreds of datasets)


def _fill_header(image: io.BytesIO, userblock: int) -> bool:
    """Write the header into the user block of ``image``; False if it does not fit."""
    ranges = {}
    with h5py.File(image, "r") as f:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset) and obj.id.get_storage_size():
                offset = obj.id.get_offset()  # None unless contiguous (h5py's default)
                if offset is not None:
                    ranges["/" + name] = (int(offset), int(obj.id.get_storage_size()))

        f.visititems(visit)
    data = image.getbuffer()
    table = {p: [off, n, hashlib.sha256(data[off:off + n]).hexdigest()]
             for p, (off, n) in sorted(ranges.items())}
    body = json.dumps({"size": len(data), "datasets": table}, sort_keys=True,
                      separators=(",", ":")).encode() + b"\n"
    if HEADER_LINE + len(body) > userblock:
        return False
    data[HEADER_LINE:userblock] = body + bytes(userblock - HEADER_LINE - len(body))
    digest = hashlib.sha256(data[HEADER_LINE:]).hexdigest().encode()
    data[:HEADER_LINE] = HEADER_MAGIC + digest + b"\n"
    return True


def _hdf5_image(sim, input_text, units, extra, userblock) -> io.BytesIO:
    """The HDF5 file of ``sim`` in memory, after an empty user block (checksum attributes set)."""
    import numba  # lazy: numba takes ~0.5 s to import; keeps this module light

    s = sim.state
    image = io.BytesIO()
    with h5py.File(image, "w", userblock_size=userblock) as f:
        f.attrs.update({
            "format": FORMAT, "version": VERSION, "dissipy_version": __version__,
            "step": int(sim.step), "noise_step": int(sim.noise_step), "seed": int(sim.seed),
            "units": units, "type_names": json.dumps(s.type_names),
            "box": json.dumps(sim.box.to_dict()),
            "integrator": json.dumps(sim.integrator.to_dict(), default=str),
            "threads": int(numba.get_num_threads()), "input": input_text,
            "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        })
        g = f.create_group("state")
        for name in s.field_names():
            if FIELDS[name].checkpoint:
                g.create_dataset(name, data=getattr(s, name))
        nl = f.create_group("neighbor")
        nl.create_dataset("reference", data=sim.nlist.reference)
        nl.attrs.update({"capacity": int(sim.nlist.capacity), "builds": int(sim.nlist.builds)})
        sm = f.create_group("simulation")
        sm.create_dataset("virial", data=sim.virial)
        sm.attrs.update({"potential_energy": float(sim.potential_energy),
                         "virial_has_thermostat": bool(sim.virial_has_thermostat)})
        ig = f.create_group("integrator")
        if hasattr(sim.integrator, "state_dict"):
            for k, a in sim.integrator.state_dict().items():
                ig.create_dataset(k, data=np.asarray(a))
        topology = getattr(sim, "topology", None)
        if topology is not None:
            tg = f.create_group("topology")
            tg.create_dataset("bonds", data=np.asarray(topology.bonds, np.int64).reshape(-1, 2))
            tg.create_dataset("angles", data=np.asarray(topology.angles,
                                                        np.int64).reshape(-1, 3))
            tg.attrs.update({"bond_types": json.dumps(list(topology.bond_types)),
                             "angle_types": json.dumps(list(topology.angle_types))})
        eg = f.create_group("extra")
        for name, content in (extra or {}).items():
            sub = eg.create_group(name)
            for k, a in content.get("arrays", {}).items():
                sub.create_dataset(k, data=np.asarray(a))
            sub.attrs.update(content.get("attrs", {}))
        f.flush()
        # digests of what h5py reads back, so that reading computes them the same way
        parts_json = json.dumps(_parts(*_read_tree(f)), sort_keys=True)
        f.attrs["checksum_parts"] = parts_json
        f.attrs["checksum"] = _checksum(parts_json)
    return image


# --------------------------------------------------------------------------------- reading
def read_checkpoint(path, particles: bool = True) -> Checkpoint:
    """Read and verify a checkpoint written by :func:`write_checkpoint`.

    Parameters
    ----------
    path : path-like
    particles : bool
        False: verify the per-particle datasets (state fields, reference positions) in
        chunks and leave them on disk (:class:`RowsOnDisk` in ``fields`` and
        ``reference``); a process then reads its own rows with
        :meth:`Checkpoint.read_rows` (a distributed resume: memory O(N/P)).

    Returns
    -------
    Checkpoint
        ``verified`` is True when the checksum matched, False for a version-1 file.

    Raises
    ------
    DamagedCheckpointError
        The file cannot be opened as a checkpoint, its header digest or its checksum
        attributes do not match (it changed after it was written: the message names the
        dataset or attribute that differs when it can tell), its structure is broken or its
        state makes no sense.
    InputError
        The file does not exist or cannot be opened (permissions), or it was written by a
        newer dissipy (a checkpoint version this one cannot read).
    """
    path = Path(path)

    def broken(what, exc=None):
        detail = f" ({type(exc).__name__}: {exc})" if exc is not None else ""
        return DamagedCheckpointError(f"{path}: damaged or not a dissipy checkpoint: "
                                      f"{what}{detail}")

    image_verified = _check_image(path)  # h5py never parses a file whose digest differs
    try:
        f = h5py.File(path, "r")
    except Exception as exc:  # noqa: BLE001 - h5py raises OSError, ValueError, ... on bad files
        raise broken("cannot open it as an HDF5 file", exc) from None
    try:
        with f:
            tree = _read_tree(f, particles)
    except Exception as exc:  # noqa: BLE001 - any failure of h5py here is a broken file
        raise broken("cannot read its contents", exc) from None
    groups, datasets, attrs = tree
    a = attrs["/"]
    if _plain(a.get("format")) != FORMAT:
        raise broken(f"no format attribute {FORMAT!r}")
    try:
        version = int(a["version"])
    except Exception as exc:  # noqa: BLE001 - missing or not an integer
        raise broken("no valid version attribute", exc) from None
    if "checksum" in a:
        try:
            _verify(path, tree)
        except DamagedCheckpointError:
            raise
        except Exception as exc:  # noqa: BLE001 - values h5py reads but that cannot be hashed
            raise broken("cannot compute its checksum", exc) from None
        verified = True
    elif image_verified or version > VERSION:
        verified = image_verified
    elif version >= 2:
        raise broken(f"a version-{version} checkpoint without its checksum attribute")
    elif version == 1:
        verified = False
    else:
        raise broken(f"version {version}")
    if version > VERSION:
        raise InputError(f"{path}: checkpoint version {version} is newer than this dissipy "
                         f"reads ({VERSION}); upgrade dissipy")
    try:
        ck = _checkpoint(groups, datasets, attrs)
    except DamagedCheckpointError:
        raise
    except Exception as exc:  # noqa: BLE001 - missing groups/attrs, bad JSON, bad types
        raise broken("its structure is broken", exc) from None
    ck.version, ck.verified = version, verified
    ck.path = str(path)
    problem = _insane(ck)
    if problem:
        raise DamagedCheckpointError(f"{path}: damaged checkpoint: {problem}",
                                     parts=(problem.split(":")[0],))
    return ck


_DAMAGED = ("damaged checkpoint: its content changed after it was written (e.g. a disk or copy "
            "error), the checksum does not match")


def _check_image(path: Path) -> bool:
    """Check the digest in the header of ``path`` before h5py reads it.

    Returns True when the header's digest matches the rest of the file, False for a file
    without a header that starts as an HDF5 file (version 1, or not a checkpoint). Raises
    :class:`DamagedCheckpointError` otherwise, naming the datasets whose bytes differ from
    the header's table when it can, and :class:`InputError` when the file cannot be read.
    """
    try:
        fh = open(path, "rb")  # noqa: SIM115 - closed by the `with` below; open errors differ
    except (FileNotFoundError, PermissionError, IsADirectoryError) as exc:
        raise InputError(f"{path}: cannot open the checkpoint ({exc.strerror})") from None
    except OSError as exc:
        raise DamagedCheckpointError(f"{path}: damaged or not a dissipy checkpoint: cannot "
                                     f"open it ({exc})") from None
    try:
        with fh:
            head = fh.read(HEADER_LINE)
            if head.startswith(HDF5_SIGNATURE):
                return False
            if not (len(head) == HEADER_LINE and head.startswith(HEADER_MAGIC)
                    and head.endswith(b"\n")):
                raise DamagedCheckpointError(
                    f"{path}: damaged or not a dissipy checkpoint: cannot open it (it starts "
                    f"with neither a dissipy checkpoint header nor an HDF5 signature)")
            h, size = hashlib.sha256(), HEADER_LINE
            while chunk := fh.read(1 << 20):
                h.update(chunk)
                size += len(chunk)
            if h.hexdigest().encode() == head[len(HEADER_MAGIC):-1]:
                return True
            words, parts = _locate(fh, size)
    except OSError as exc:  # a read error: the medium is damaged
        raise DamagedCheckpointError(f"{path}: damaged checkpoint: cannot read it "
                                     f"({exc})") from None
    raise DamagedCheckpointError(f"{path}: {_DAMAGED}: {words}", parts=parts)


def _locate(fh, size: int):
    """``(words, parts)``: what differs from the header's table of ``fh`` (``size`` bytes)."""
    try:
        fh.seek(HEADER_LINE)
        table = json.loads(fh.readline(1 << 24))
        written, datasets = int(table["size"]), dict(table["datasets"])
    except Exception:  # noqa: BLE001 - the header itself is damaged: cannot tell more
        return "which part differs cannot be told (the header is damaged)", ()
    differ = []
    for p, (offset, n, digest) in sorted(datasets.items()):
        fh.seek(offset)
        if hashlib.sha256(fh.read(n)).hexdigest() != digest:
            differ.append(p)
    words = [f"the dataset {p} differs" for p in differ[:8]]
    if len(differ) > 8:
        words.append(f"and {len(differ) - 8} more")
    if size != written:
        words.insert(0, f"the file has {size} bytes, not the {written} written"
                        + (" (truncated)" if size < written else ""))
    if not words:
        words = [("the HDF5 metadata, an attribute or the checksum differ (not the data of a "
                  "dataset)")]
    return "; ".join(words), tuple(differ)


def _plain(v):
    """A string attribute as ``str`` (h5py may give bytes), anything else unchanged."""
    return v.decode("utf-8", "replace") if isinstance(v, bytes) else v


def _verify(path, tree) -> None:
    """Raise :class:`DamagedCheckpointError` unless the checksum of ``tree`` matches."""
    a = tree[2]["/"]
    stored = _plain(a["checksum"])
    parts = _parts(*tree)
    if isinstance(stored, str) and _checksum(json.dumps(parts, sort_keys=True)) == stored:
        return
    head = f"{path}: {_DAMAGED}"
    try:
        saved = json.loads(_plain(a["checksum_parts"]))
        if not isinstance(saved, dict):
            raise TypeError("checksum_parts is not a JSON object")
    except Exception:  # noqa: BLE001 - the list of digests is damaged too: cannot tell more
        raise DamagedCheckpointError(f"{head}; which part differs cannot be told") from None
    differ = sorted(k for k in set(parts) | set(saved) if parts.get(k) != saved.get(k))
    words = []
    for k in differ[:8]:
        state = "missing" if k not in parts else "unexpected" if k not in saved else "differs"
        words.append(f"{_describe(k)} {state}")
    if len(differ) > 8:
        words.append(f"and {len(differ) - 8} more")
    if not differ:  # every part is as written: the checksum attribute itself changed
        differ, words = ["/@checksum"], ["the checksum attribute itself differs"]
    raise DamagedCheckpointError(f"{head}: {'; '.join(words)}", parts=differ)


def _checkpoint(groups, datasets, attrs) -> Checkpoint:
    """A :class:`Checkpoint` from the read tree (KeyError etc. when the structure is broken)."""
    a = attrs["/"]

    def under(prefix):
        return {p[len(prefix):]: v for p, v in datasets.items()
                if p.startswith(prefix) and "/" not in p[len(prefix):]}

    for g in ("/state/", "/neighbor/", "/simulation/", "/integrator/", "/extra/"):
        if g not in groups:
            raise KeyError(f"no group {g}")
    fields = under("/state/")
    missing = {"positions", "velocities", "masses", "typeid"} - set(fields)
    if missing:
        raise KeyError(f"no fields {sorted(missing)}")
    extra_names = sorted(g[len("/extra/"):-1] for g in groups
                         if g.startswith("/extra/") and g.count("/") == 3)
    type_names = json.loads(_plain(a["type_names"]))
    if not (isinstance(type_names, list) and all(isinstance(t, str) for t in type_names)):
        raise TypeError("type_names is not a list of strings")
    return Checkpoint(
        step=int(a["step"]), noise_step=int(a["noise_step"]), seed=int(a["seed"]),
        units=str(_plain(a["units"])), type_names=type_names,
        box=Box(**json.loads(_plain(a["box"]))), fields=fields,
        reference=datasets["/neighbor/reference"],
        capacity=int(attrs["/neighbor"]["capacity"]), input_text=str(_plain(a["input"])),
        potential_energy=float(attrs["/simulation"]["potential_energy"]),
        virial=datasets["/simulation/virial"],
        virial_has_thermostat=bool(attrs["/simulation"]["virial_has_thermostat"]),
        integrator=json.loads(_plain(a["integrator"])),
        integrator_state=under("/integrator/"),
        extra={name: {"arrays": under(f"/extra/{name}/"), "attrs": dict(attrs[f"/extra/{name}"])}
               for name in extra_names},
        threads=int(a.get("threads", 0)),
        topology=_topology(datasets, attrs))


def _topology(datasets, attrs) -> dict:
    """The ``/topology`` group as a dict (``{}`` when the file has none)."""
    if "/topology" not in attrs:
        return {}
    t = attrs["/topology"]
    return {"bonds": np.asarray(datasets["/topology/bonds"], np.int64).reshape(-1, 2),
            "angles": np.asarray(datasets["/topology/angles"], np.int64).reshape(-1, 3),
            "bond_types": json.loads(_plain(t["bond_types"])),
            "angle_types": json.loads(_plain(t["angle_types"]))}


def _insane(ck: Checkpoint) -> str:
    """What makes no sense in ``ck`` (``"<field>: why"``), or ``""``."""
    if isinstance(ck.fields["positions"], RowsOnDisk):
        return _insane_on_disk(ck)
    pos = np.asarray(ck.fields["positions"])
    if pos.ndim != 2 or pos.shape[1] != 3:
        return f"positions: shape {pos.shape}, not (N, 3)"
    n = pos.shape[0]
    for name, a in ck.fields.items():
        spec = FIELDS.get(name)
        a = np.asarray(a)
        if spec is not None and a.shape != (n, *spec.shape):
            return f"{name}: shape {a.shape}, not {(n, *spec.shape)} as positions say"
        if spec is not None and a.dtype.kind != np.dtype(spec.dtype).kind:
            return f"{name}: dtype {a.dtype}, not {np.dtype(spec.dtype)}"
    for name in ("positions", "velocities", "masses"):
        bad = ~np.isfinite(ck.fields[name])
        if bad.any():
            return f"{name}: {int(bad.sum())} values are not finite"
    typeid = ck.fields["typeid"]
    if n and (typeid.min() < 0 or typeid.max() >= len(ck.type_names)):
        return (f"typeid: values in [{typeid.min()}, {typeid.max()}], not within the "
                f"{len(ck.type_names)} type names")
    if np.asarray(ck.reference).shape != (n, 3):
        return f"reference: shape {np.asarray(ck.reference).shape}, not ({n}, 3)"
    if ck.step < 0:
        return f"step: {ck.step} < 0"
    return ""


def _insane_on_disk(ck: Checkpoint) -> str:
    """:func:`_insane` from what the chunked pass of each :class:`RowsOnDisk` found."""
    pos = ck.fields["positions"]
    if len(pos.shape) != 2 or pos.shape[1] != 3:
        return f"positions: shape {pos.shape}, not (N, 3)"
    n = pos.shape[0]
    for name, a in ck.fields.items():
        spec = FIELDS.get(name)
        if spec is not None and a.shape != (n, *spec.shape):
            return f"{name}: shape {a.shape}, not {(n, *spec.shape)} as positions say"
        if spec is not None and a.dtype.kind != np.dtype(spec.dtype).kind:
            return f"{name}: dtype {a.dtype}, not {np.dtype(spec.dtype)}"
    for name in ("positions", "velocities", "masses"):
        if ck.fields[name].nonfinite:
            return f"{name}: {ck.fields[name].nonfinite} values are not finite"
    typeid = ck.fields["typeid"]
    if n and (typeid.min < 0 or typeid.max >= len(ck.type_names)):
        return (f"typeid: values in [{typeid.min}, {typeid.max}], not within the "
                f"{len(ck.type_names)} type names")
    if ck.reference.shape != (n, 3):
        return f"reference: shape {ck.reference.shape}, not ({n}, 3)"
    if ck.step < 0:
        return f"step: {ck.step} < 0"
    return ""


class CheckpointRows:
    """The rows of a checkpoint read with ``particles=False``, as a row source for
    :class:`dissipy.parallel.Domain` (``domain.source``): each rank reads only its rows.

    :meth:`rows` reads the file in chunks of :data:`ROWS_CHUNK` rows and keeps the rows whose
    saved position or list reference position ``select`` accepts (the cells a rank holds
    at the first build from the positions and at the restored list from the reference),
    in the saved order; it makes them the checkpoint's ``fields`` and ``reference``, which
    :func:`restore` then installs.
    """

    def __init__(self, ck: Checkpoint):
        self.ck = ck
        self.n = ck.fields["positions"].shape[0]
        self.type_names = list(ck.type_names)
        self._disk = dict(ck.fields, _reference=ck.reference)  # RowsOnDisk each

    def _read(self, keep_of_chunk):
        ck, disk = self.ck, self._disk
        names = [k for k in disk if k != "_reference"]
        got = {k: [] for k in disk}
        got["_row"] = []
        with h5py.File(ck.path, "r") as f:
            data = {k: f[disk[k].path] for k in names}
            ref = f[disk["_reference"].path]
            for lo in range(0, self.n, ROWS_CHUNK):
                hi = min(self.n, lo + ROWS_CHUNK)
                r, p = ref[lo:hi], data["positions"][lo:hi]
                keep = np.flatnonzero(keep_of_chunk(lo, r, p))
                if not keep.size:
                    continue
                got["_reference"].append(r[keep])
                got["_row"].append(lo + keep)
                for k in names:
                    got[k].append(p[keep] if k == "positions" else data[k][lo:hi][keep])
        rows = got.pop("_row")
        out = {k: np.concatenate(parts) if parts else
               np.zeros((0, *disk[k].shape[1:]), disk[k].dtype) for k, parts in got.items()}
        out["_row"] = np.concatenate(rows) if rows else np.zeros(0, np.int64)
        return out

    def rows(self, select, chunk: int = ROWS_CHUNK) -> State:
        """This rank's rows (class docstring), installed as the checkpoint's fields."""
        got = self._read(lambda lo, r, p: np.asarray(select(r), bool)
                         | np.asarray(select(p), bool))
        got.pop("_row")
        self.ck.reference = got.pop("_reference")
        self.ck.fields = got
        return self.ck.state()

    def template(self) -> State:
        """The first saved row, for the checks made before a rank takes its rows."""
        got = self._read(lambda lo, r, p: np.arange(lo, lo + r.shape[0]) < 1)
        got.pop("_reference"), got.pop("_row")
        f = dict(got)
        core = {k: f.pop(k) for k in ("positions", "velocities", "masses", "typeid")}
        return State(core["positions"], core["velocities"], core["masses"], core["typeid"],
                     self.type_names, **f)


class CheckpointFillRows(CheckpointRows):
    """A file fill from a checkpoint (``system.fill.method = "file"``, an ``.h5`` path) made
    rank by rank: the rows of :func:`read_checkpoint_state`'s state, bit for bit, that a
    selection of positions keeps, with what the fill changes (:func:`dissipy.config.build
    ._fill`): the input's masses per type (``masses``, or None: the file's), new velocities
    from Maxwell-Boltzmann in file order (``velocities = (seed, temperature)``, or None),
    then ``finish(state, None)``. The velocity draw is made for every row of the file in
    chunks (:func:`dissipy.state.fill_rows.velocities_of_masses`), the masses read in
    chunks too."""

    def __init__(self, ck, type_names, masses=None, velocities=None, finish=None):
        super().__init__(ck)
        self.remap = type_ids(list(ck.type_names), list(type_names), ck.path)
        self.type_names = list(type_names)
        self.masses = None if masses is None else np.asarray(masses, dtype=np.float64)
        self.velocities, self.finish = velocities, finish

    def _masses_of(self):
        """``masses_of(a, b)``: the masses of file rows ``a:b`` as the fill has them, read
        a block of :data:`ROWS_CHUNK` rows at a time (the pairwise sum asks for 128)."""
        f = h5py.File(self.ck.path, "r")
        name = "typeid" if self.masses is not None else "masses"
        dset, block = f[self._disk[name].path], {"lo": -1, "hi": -1, "a": None}

        def masses_of(a, b):
            if not (block["lo"] <= a and b <= block["hi"]):
                hi = max(b, min(self.n, a + ROWS_CHUNK))
                block.update(lo=a, hi=hi, a=np.asarray(dset[a:hi]))
            got = block["a"][a - block["lo"]:b - block["lo"]]
            return self.masses[self.remap[got]] if self.masses is not None else got

        return f, masses_of

    def _state(self, got, draw: bool = True) -> State:
        rows = got.pop("_row")
        got.pop("_reference")
        got.pop("forces", None)
        typeid = self.remap[got.pop("typeid")]
        masses = got.pop("masses")
        if self.masses is not None:
            masses = self.masses[typeid]
        vel = got.pop("velocities")
        if self.velocities is not None and draw:
            seed, t = self.velocities
            f, masses_of = self._masses_of()
            with f:
                vel = velocities_of_masses(np.random.Generator(np.random.Philox(seed)), self.n,
                                           masses_of, t, rows)
        pos = got.pop("positions")
        state = State(pos, vel, masses, typeid, self.type_names, **got)
        if self.finish is not None:
            self.finish(state, None)
        return state

    def rows(self, select, chunk: int = ROWS_CHUNK) -> State:
        return self._state(self._read(lambda lo, r, p: np.asarray(select(p), bool)))

    def template(self) -> State:
        return self._state(self._read(lambda lo, r, p: np.arange(lo, lo + r.shape[0]) < 1),
                           draw=False)


def restore(sim, ck: Checkpoint) -> None:
    """Continue ``sim`` (built from the same input) from checkpoint ``ck``.

    Raises :class:`InputError` when the checkpoint lacks what the integrator carries between
    steps (the internal energies or the integrator state of a DPDE run).
    """
    integ = sim.integrator
    if getattr(integ, "laws", None) is not None and "internal_energy" not in ck.fields:
        raise InputError("the checkpoint has no internal energies: it was not written by a "
                         f"DPDE run, and {type(integ).__name__} cannot continue it")
    if hasattr(integ, "state_dict"):
        missing = sorted(set(integ.state_dict()) - set(ck.integrator_state))
        if missing:
            raise InputError(f"the checkpoint lacks the integrator state {missing} of "
                             f"{type(integ).__name__}: the run cannot continue exactly")
    sim.restore_state(ck.state(), ck.step, ck.reference, noise_step=ck.noise_step,
                      capacity=ck.capacity, potential_energy=ck.potential_energy,
                      virial=ck.virial,
                      virial_has_thermostat=ck.virial_has_thermostat)
    if ck.integrator_state and hasattr(sim.integrator, "load_state_dict"):
        sim.integrator.load_state_dict(ck.integrator_state)


def read_checkpoint_state(path, type_names, units):
    """``(State, Box)`` saved in a dissipy checkpoint, in the input's internal units."""
    ck = read_checkpoint(path)
    if ck.units != units.name:
        raise InputError(f"{path}: written in units = {ck.units!r}, but the input has "
                         f"units = {units.name!r}")
    fields = dict(ck.fields)
    fields.pop("forces", None)
    file_types = list(ck.type_names)
    typeid = type_ids(file_types, list(type_names), path)[fields.pop("typeid")]

    out = dict(fields)
    box = ck.box
    core = {k: out.pop(k) for k in ("positions", "velocities", "masses")}
    state = State(core["positions"], core["velocities"], core["masses"], typeid,
                  list(type_names), **out)
    return state, box


def read_checkpoint_topology(path) -> dict | None:
    """The bonds and angles (as tags, with their type names) saved in a checkpoint, or None
    when it holds no bonded molecules (keys as :attr:`Checkpoint.topology`). The particles'
    rows are verified in chunks, not kept."""
    return read_checkpoint(path, particles=False).topology or None
