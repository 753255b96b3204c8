"""The communicator of a run: MPI through mpi4py when launched by ``mpiexec``, else one process.

:func:`world` returns a :class:`Comm`. Without an MPI launcher in the environment (or
without mpi4py) it is :class:`SerialComm`, and a run is exactly the single-process run of
before: mpi4py is not even imported. Under ``mpiexec -n P`` (MPICH's ``PMI_SIZE``, Open
MPI's ``OMPI_COMM_WORLD_SIZE``, Slurm's ``PMI_SIZE``/``SLURM_NTASKS`` with PMI) it wraps
``MPI.COMM_WORLD``.

Only what the domain decomposition needs: a rank and a size, collective reductions of
small Python values, gathers of pickled objects, and the point-to-point exchange of NumPy
buffers between neighbours (:meth:`Comm.exchange`). Every call is collective on all ranks
unless said otherwise.
"""

import os
import pickle

import numpy as np

#: environment variables that an MPI launcher sets in every process it starts
LAUNCHER_VARIABLES = ("PMI_SIZE", "OMPI_COMM_WORLD_SIZE", "MPI_LOCALNRANKS", "PMIX_RANK")


class Comm:
    """Interface of a communicator (see :class:`SerialComm` for the one-process meaning)."""

    rank = 0
    size = 1

    def allreduce_max(self, value):
        """The largest ``value`` of all ranks."""
        raise NotImplementedError

    def allreduce_sum_int(self, value: int) -> int:
        """The sum of the integers ``value`` of all ranks (exact, any order)."""
        raise NotImplementedError

    def allreduce_sum_array(self, values: np.ndarray) -> np.ndarray:
        """The element-wise sum of the int64 arrays ``values`` of all ranks (exact)."""
        raise NotImplementedError

    def allreduce_disjoint(self, values: np.ndarray) -> np.ndarray:
        """The element-wise sum of the float64 arrays ``values`` of all ranks, where each
        element is non-zero on one rank at most (every other rank gives 0.0): exact, the same
        bits on every rank whatever the order of the sum."""
        raise NotImplementedError

    def allgather(self, obj) -> list:
        """Every rank's ``obj``, in rank order, on every rank."""
        raise NotImplementedError

    def gather(self, obj, root: int = 0):
        """Every rank's ``obj`` in rank order on ``root``; None elsewhere."""
        raise NotImplementedError

    def bcast(self, obj, root: int = 0):
        """``root``'s ``obj`` on every rank."""
        raise NotImplementedError

    def alltoall(self, objs: list) -> list:
        """``objs[q]`` goes to rank ``q``; returns what every rank sent to this one."""
        raise NotImplementedError

    def exchange(self, sends: dict, recvs: dict) -> None:
        """Point-to-point: send ``sends[q]`` (a contiguous float64 array) to rank ``q`` and
        receive into ``recvs[q]`` (preallocated) from rank ``q``; returns when all are done."""
        raise NotImplementedError

    def send(self, obj, dest: int) -> None:
        """Point-to-point, not collective: send the pickled ``obj`` to rank ``dest``."""
        raise NotImplementedError

    def recv(self, source: int):
        """Point-to-point, not collective: the object rank ``source`` sent with :meth:`send`."""
        raise NotImplementedError

    def barrier(self) -> None:
        """Wait for every rank."""

    def abort(self, code: int) -> None:
        """End every rank of the job at once with exit status ``code``."""
        raise SystemExit(code)


class SerialComm(Comm):
    """One process: every collective is the identity."""

    def allreduce_max(self, value):
        return value

    def allreduce_sum_int(self, value: int) -> int:
        return int(value)

    def allreduce_sum_array(self, values: np.ndarray) -> np.ndarray:
        return np.array(values, dtype=np.int64)

    def allreduce_disjoint(self, values: np.ndarray) -> np.ndarray:
        return np.array(values, dtype=np.float64)

    def allgather(self, obj) -> list:
        return [obj]

    def gather(self, obj, root: int = 0):
        return [obj]

    def bcast(self, obj, root: int = 0):
        return obj

    def alltoall(self, objs: list) -> list:
        return list(objs)

    def exchange(self, sends: dict, recvs: dict) -> None:
        if sends or recvs:
            raise ValueError("a single process has no neighbours to exchange with")

    def send(self, obj, dest: int) -> None:
        raise ValueError("a single process has no other rank to send to")

    def recv(self, source: int):
        raise ValueError("a single process has no other rank to receive from")


class MPIComm(Comm):
    """``MPI.COMM_WORLD`` (or another mpi4py communicator)."""

    def __init__(self, comm):
        self._comm = comm
        self.rank = comm.Get_rank()
        self.size = comm.Get_size()
        from mpi4py import MPI  # noqa: PLC0415 (already imported by world())
        self._mpi = MPI

    def allreduce_max(self, value):
        return self._comm.allreduce(value, op=self._mpi.MAX)

    def allreduce_sum_int(self, value: int) -> int:
        return int(self._comm.allreduce(int(value), op=self._mpi.SUM))

    def allreduce_sum_array(self, values: np.ndarray) -> np.ndarray:
        send = np.ascontiguousarray(values, dtype=np.int64)
        out = np.empty_like(send)
        self._comm.Allreduce(send, out, op=self._mpi.SUM)
        return out

    def allreduce_disjoint(self, values: np.ndarray) -> np.ndarray:
        send = np.ascontiguousarray(values, dtype=np.float64)
        out = np.empty_like(send)
        self._comm.Allreduce(send, out, op=self._mpi.SUM)
        return out

    def allgather(self, obj) -> list:
        return self._comm.allgather(obj)

    def gather(self, obj, root: int = 0):
        return self._comm.gather(obj, root=root)

    def bcast(self, obj, root: int = 0):
        return self._comm.bcast(obj, root=root)

    def send(self, obj, dest: int) -> None:
        self._comm.send(obj, dest=dest, tag=78)

    def recv(self, source: int):
        return self._comm.recv(source=source, tag=78)

    def alltoall(self, objs: list) -> list:
        return self._comm.alltoall(objs)

    def exchange(self, sends: dict, recvs: dict) -> None:
        reqs = [self._comm.Irecv(recvs[q], source=q, tag=77) for q in sorted(recvs)]
        reqs += [self._comm.Isend(np.ascontiguousarray(sends[q]), dest=q, tag=77)
                 for q in sorted(sends)]
        self._mpi.Request.Waitall(reqs)

    def barrier(self) -> None:
        self._comm.Barrier()

    def abort(self, code: int) -> None:
        self._comm.Abort(int(code))


_WORLD = None


def launched_by_mpi() -> bool:
    """Whether an MPI launcher (``mpiexec``, ``srun``) started this process."""
    return any(k in os.environ for k in LAUNCHER_VARIABLES)


def world() -> Comm:
    """The communicator of this process (created once).

    :class:`MPIComm` over ``MPI.COMM_WORLD`` when an MPI launcher started the process and
    mpi4py can be imported, else :class:`SerialComm`. Started by ``mpiexec -n P`` (P > 1)
    without mpi4py, it raises :class:`ImportError` naming the extra to install, rather than
    running P independent copies of the job.
    """
    global _WORLD
    if _WORLD is None:
        if not launched_by_mpi():
            _WORLD = SerialComm()
        else:
            try:
                from mpi4py import MPI  # noqa: PLC0415 (only under an MPI launcher)
            except ImportError as exc:
                size = int(os.environ.get("PMI_SIZE", os.environ.get(
                    "OMPI_COMM_WORLD_SIZE", "1")))
                if size > 1:
                    raise ImportError(
                        f"started by an MPI launcher with {size} processes, but mpi4py is "
                        "not installed: pip install 'dissipy[mpi]' (mpi4py and the mpich "
                        "wheel, whose mpiexec lands in the environment's bin/)") from exc
                _WORLD = SerialComm()
            else:
                comm = MPI.COMM_WORLD
                _WORLD = MPIComm(comm) if comm.Get_size() > 1 else SerialComm()
    return _WORLD


def portable_exception(exc) -> bytes:
    """``exc`` pickled, to be raised on another rank; a RuntimeError with its text where
    ``exc`` cannot be pickled and unpickled."""
    try:
        payload = pickle.dumps(exc)
        pickle.loads(payload)
    except Exception:  # noqa: BLE001 - an exception that does not travel
        payload = pickle.dumps(RuntimeError(str(exc)))
    return payload


def on_root(comm, fn):
    """Run ``fn()`` on rank 0; return its value on every rank, or raise its exception on
    every rank (a copy where it can be pickled, else a RuntimeError with its text)."""
    value, error = None, None
    if comm.rank == 0:
        try:
            value = fn()
        except BaseException as exc:  # noqa: BLE001 - handed to every rank
            error = exc
    if comm.size == 1:
        if error is not None:
            raise error
        return value
    payload = None if error is None else portable_exception(error)
    payload, value = comm.bcast((payload, value if error is None else None))
    if payload is not None:
        if error is not None:
            raise error
        raise pickle.loads(payload)
    return value
