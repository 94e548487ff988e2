"""A restricted unpickler for the release's ``.cpkl`` files: numpy arrays, builtin containers
and torch tensors (read as numpy arrays, without importing torch); any other global is
refused by name, so a hostile pickle cannot run code.

Torch tensors pickled with :func:`pickle.dump` reduce to ``torch._utils._rebuild_tensor_v2``
of a storage that reduces to ``torch.storage._load_from_bytes(b)``, where ``b`` is torch's
own serialization of the storage: the legacy format (a magic number, a version, system
info, a pickle with persistent storage ids, the storage keys, then per storage its element
count as int64 and its raw bytes) or, from newer writers, a zip archive (``data.pkl`` plus
one ``data/<key>`` record per storage).  Both are parsed here with the same restrictions.
"""

from __future__ import annotations

import collections
import io
import pickle
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy._core import multiarray as _multiarray
from numpy._core import numeric as _numeric

from i24_msgs_py.errors import I24Error

__all__ = ["PickleRefused", "load_pickle", "loads_pickle"]

_LEGACY_MAGIC = 0x1950A86A20F9469CFC6C
#: torch storage class name -> numpy dtype (little endian, as torch writes them)
_STORAGE_DTYPES = {
    "DoubleStorage": "<f8", "FloatStorage": "<f4", "HalfStorage": "<f2", "LongStorage": "<i8",
    "IntStorage": "<i4", "ShortStorage": "<i2", "CharStorage": "i1", "ByteStorage": "u1",
    "BoolStorage": "?", "UntypedStorage": "u1",
}
_NUMPY_GLOBALS = {
    ("numpy.core.multiarray", "_reconstruct"), ("numpy._core.multiarray", "_reconstruct"),
    ("numpy.core.multiarray", "scalar"), ("numpy._core.multiarray", "scalar"),
    ("numpy", "ndarray"), ("numpy", "dtype"),
    ("numpy.core.numeric", "_frombuffer"), ("numpy._core.numeric", "_frombuffer"),
}
_BUILTINS = {("builtins", "set"): set, ("builtins", "frozenset"): frozenset,
             ("builtins", "complex"): complex, ("builtins", "slice"): slice,
             ("collections", "OrderedDict"): collections.OrderedDict}


def _latin1(text: str, encoding: str = "latin1") -> bytes:
    """``_codecs.encode`` as protocol-2 pickles use it for bytes (latin-1 only)."""
    if encoding not in ("latin1", "latin-1") or not isinstance(text, str):
        raise PickleRefused(f"refused _codecs.encode with encoding {encoding!r}")
    return text.encode("latin1")


class PickleRefused(I24Error):
    """A pickle names a global outside the allowed set, or is malformed."""


@dataclass(frozen=True)
class _StorageType:
    dtype: np.dtype[Any]


class _Storage:
    """A torch storage being read: its dtype and element count, then its data."""

    def __init__(self, dtype: np.dtype[Any], numel: int) -> None:
        self.dtype, self.numel = dtype, numel
        self.array: np.ndarray | None = None


def _rebuild_tensor(storage: Any, offset: int, size: tuple[int, ...], stride: tuple[int, ...],
                    *_: Any) -> np.ndarray:
    """``torch._utils._rebuild_tensor(_v2)`` as a numpy array, bounds checked."""
    data = storage.array if isinstance(storage, _Storage) else storage
    if not isinstance(data, np.ndarray):
        raise PickleRefused("a tensor's storage is not a storage")
    size, stride = tuple(int(s) for s in size), tuple(int(s) for s in stride)
    if len(size) != len(stride) or any(s < 0 for s in size + stride) or offset < 0:
        raise PickleRefused(f"a tensor has an invalid size {size} / stride {stride}")
    if 0 in size:
        return np.zeros(size, data.dtype)
    last = int(offset) + sum((n - 1) * s for n, s in zip(size, stride, strict=True))
    if last >= len(data):
        raise PickleRefused(f"a tensor reaches element {last} of a storage of {len(data)}")
    view = np.lib.stride_tricks.as_strided(data[int(offset):], size,
                                           [s * data.itemsize for s in stride])
    return np.array(view)


class _Restricted(pickle.Unpickler):
    """Admits numpy, builtin containers and torch's tensor reconstruction, nothing else."""

    def __init__(self, file: io.BufferedIOBase, storages: dict[str, _Storage] | None = None,
                 zip_file: zipfile.ZipFile | None = None, prefix: str = "") -> None:
        super().__init__(file)
        self.storages = {} if storages is None else storages
        self.zip_file, self.prefix = zip_file, prefix

    def find_class(self, module: str, name: str) -> Any:
        module = "builtins" if module == "__builtin__" else module   # protocol 2 names
        if (module, name) in _NUMPY_GLOBALS:
            if name == "_frombuffer":
                return _numeric._frombuffer  # type: ignore[attr-defined]
            return getattr(_multiarray if name in ("_reconstruct", "scalar") else np, name)
        if (module, name) == ("_codecs", "encode"):
            return _latin1
        if (module, name) in _BUILTINS:
            return _BUILTINS[(module, name)]
        if module == "torch._utils" and name in ("_rebuild_tensor_v2", "_rebuild_tensor"):
            return _rebuild_tensor
        if module == "torch.storage" and name == "_load_from_bytes":
            return _load_storage_bytes
        if module == "torch" and name in _STORAGE_DTYPES:
            return _StorageType(np.dtype(_STORAGE_DTYPES[name]))
        raise PickleRefused(f"refused global {module}.{name} (only numpy arrays, builtin "
                            "containers and torch tensors are read)")

    def persistent_load(self, pid: Any) -> Any:
        if not (isinstance(pid, tuple) and len(pid) >= 5 and pid[0] == "storage"):
            raise PickleRefused(f"refused persistent id {pid!r:.80}")
        kind, key, numel = pid[1], str(pid[2]), int(pid[4])
        dtype = kind.dtype if isinstance(kind, _StorageType) else np.dtype("u1")
        if self.zip_file is not None:   # zip format: numel is in bytes there
            return self._zip_storage(key, dtype)
        storage = self.storages.setdefault(key, _Storage(dtype, numel))
        if len(pid) > 5 and pid[5] is not None:
            raise PickleRefused("storage views (legacy view metadata) are not supported")
        return storage

    def _zip_storage(self, key: str, dtype: np.dtype[Any]) -> _Storage:
        assert self.zip_file is not None
        try:
            raw = self.zip_file.read(f"{self.prefix}data/{key}")
        except KeyError:
            raise PickleRefused(f"zip storage record data/{key} is missing") from None
        storage = _Storage(dtype, len(raw) // dtype.itemsize)
        storage.array = np.frombuffer(raw[: storage.numel * dtype.itemsize], dtype).copy()
        return storage


def _load_storage_bytes(data: bytes) -> np.ndarray:
    """``torch.storage._load_from_bytes``: a storage serialized by ``torch.save``."""
    if not isinstance(data, bytes | bytearray):
        raise PickleRefused("torch.storage._load_from_bytes without bytes")
    if data[:2] == b"PK":
        return _load_zip_storage(bytes(data))
    f = io.BytesIO(data)
    if _Restricted(f).load() != _LEGACY_MAGIC:
        raise PickleRefused("a torch storage with an unknown serialization (bad magic number)")
    _Restricted(f).load()          # protocol version
    _Restricted(f).load()          # system info
    storages: dict[str, _Storage] = {}
    result = _Restricted(f, storages).load()
    for key in _Restricted(f).load():
        storage = storages.get(str(key))
        if storage is None:
            raise PickleRefused(f"storage key {key!r} was not declared")
        count = int(np.frombuffer(f.read(8), "<i8")[0])
        raw = f.read(count * storage.dtype.itemsize)
        if count != storage.numel or len(raw) != count * storage.dtype.itemsize:
            raise PickleRefused(f"storage {key!r} is truncated or has a wrong length")
        storage.array = np.frombuffer(raw, storage.dtype).copy()
    if not isinstance(result, _Storage) or result.array is None:
        raise PickleRefused("a torch storage pickle that holds no storage")
    return result.array


def _load_zip_storage(data: bytes) -> np.ndarray:
    with zipfile.ZipFile(io.BytesIO(data)) as z:
        pkl = next((n for n in z.namelist() if n.endswith("data.pkl")), None)
        if pkl is None:
            raise PickleRefused("a torch zip archive without data.pkl")
        prefix = pkl[: -len("data.pkl")]
        result = _Restricted(io.BytesIO(z.read(pkl)), zip_file=z, prefix=prefix).load()
    if isinstance(result, _Storage) and result.array is not None:
        return result.array
    if isinstance(result, np.ndarray):
        return result
    raise PickleRefused("a torch zip archive that holds no storage")


def loads_pickle(data: bytes, source: str = "<bytes>") -> Any:
    """Unpickle ``data`` with the restrictions; errors name ``source``."""
    try:
        return _Restricted(io.BytesIO(data)).load()
    except PickleRefused as exc:
        raise PickleRefused(f"{source}: {exc}") from None
    except (pickle.UnpicklingError, EOFError, ValueError, TypeError, AttributeError,
            IndexError, KeyError, zipfile.BadZipFile) as exc:
        raise PickleRefused(f"{source}: not a readable pickle ({type(exc).__name__}: "
                            f"{exc})") from None


def load_pickle(path: str | Path) -> Any:
    """Read a ``.cpkl`` / ``.pkl`` file with :func:`loads_pickle`."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise I24Error(f"{path}: no such file") from None
    return loads_pickle(data, str(path))
