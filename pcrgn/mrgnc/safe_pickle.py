"""Loading pickles from a peer without running its code: plain data and numeric numpy arrays only.

`pickle.loads` calls whatever callable the stream names, so the challenge's server ran any code
a client sent as a "grasp". `loads` here runs Python's own unpickler with every opcode that calls
or builds something replaced by a checked version:

- a global may only name numpy's array, dtype and scalar reconstructors (both module spellings,
  numpy 1 and 2) or `_codecs.encode` for latin-1 text, and each is swapped for a wrapper that
  checks its arguments (a plain numeric dtype, a buffer of exactly the declared size); so is
  `bytes()` with no arguments (protocol 2's empty bytes);
- REDUCE may call only those wrappers, BUILD may set only the state of a fresh dtype or array,
  and that state is checked first; NEWOBJ, INST, OBJ, extension codes and persistent ids are
  refused;
- the result is walked (with a node budget, against shared-reference bombs) and must be made of
  dicts, lists, tuples, str, bytes, numbers, bools, None and numeric numpy arrays or scalars.

Anything else raises `RefusedPickle`, with nothing executed.
"""

from __future__ import annotations

import io
import math
import pickle
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np

PLAIN_DTYPES = frozenset({"b1", "i1", "i2", "i4", "i8", "u1", "u2", "u4", "u8", "f2", "f4", "f8"})
"""numpy dtypes a pickle may carry: bool, integers and floats (no objects, strings or records)."""
BYTE_ORDERS = frozenset("<>|=")
MAX_NODES = 100_000
"""The most values the result may hold, counting shared ones each time they are reached."""
MAX_DEPTH = 32


class RefusedPickle(ValueError):
    """A pickle that names something other than plain data, or is malformed; the message says what."""


def _plain_dtype(dtype: object) -> np.dtype:
    if not isinstance(dtype, np.dtype) or dtype.hasobject or dtype.str[1:] not in PLAIN_DTYPES:
        raise RefusedPickle(f"refused dtype {dtype!r}: only bool, integer and float arrays are accepted")
    return dtype


def _make_dtype(name: object, align: object = False, copy: object = True) -> np.dtype:
    if not isinstance(name, str) or name not in PLAIN_DTYPES or align not in (False, 0) or copy not in (True, 1):
        raise RefusedPickle(f"refused dtype {name!r}: only bool, integer and float arrays are accepted")
    return np.dtype(name, align=False, copy=True)  # a copy: BUILD sets its byte order, never a shared dtype's


def _reconstruct(cls: object, shape: object, code: object) -> np.ndarray:
    """numpy's `_reconstruct(ndarray, (0,), b'b')`: an empty array that BUILD then fills."""
    if cls is not np.ndarray or shape != (0,) or code != b"b":
        raise RefusedPickle("refused array reconstruction with unusual arguments")
    return np.ndarray((0,), np.uint8)


def _shape(shape: object) -> tuple[int, ...]:
    if not isinstance(shape, tuple) or len(shape) > MAX_DEPTH or not all(isinstance(n, int) and n >= 0 for n in shape):
        raise RefusedPickle(f"refused array shape {shape!r}")
    return shape


def _sized(data: object, shape: tuple[int, ...], dtype: np.dtype) -> bytes:
    """`data` as bytes when it holds exactly the array's bytes."""
    if not isinstance(data, (bytes, bytearray)) or len(data) != math.prod(shape) * dtype.itemsize:
        raise RefusedPickle(f"array data does not match its shape {shape} and dtype {dtype}")
    return bytes(data)


def _frombuffer(buffer: object, dtype: object, shape: object, order: object) -> np.ndarray:
    """numpy's protocol-5 array constructor, on an in-band buffer of the exact size."""
    dtype, shape = _plain_dtype(dtype), _shape(shape)
    if order not in ("C", "F"):
        raise RefusedPickle(f"refused array order {order!r}")
    data = _sized(buffer, shape, dtype)
    return np.frombuffer(data, dtype).reshape(shape, order=order).copy(order="K")


def _scalar(dtype: object, data: object) -> np.generic:
    dtype = _plain_dtype(dtype)
    return np.frombuffer(_sized(data, (), dtype), dtype)[0]


def _latin1(text: object, encoding: object) -> bytes:
    """`_codecs.encode(text, "latin1")`: how protocol 2 writes bytes."""
    if not isinstance(text, str) or encoding != "latin1":
        raise RefusedPickle("refused _codecs.encode with anything but latin1 text")
    return text.encode("latin1")


def _empty_bytes(*args: object) -> bytes:
    """`bytes()`: how protocol 2 writes empty bytes (an empty array's data)."""
    if args:
        raise RefusedPickle("refused bytes() with arguments")
    return b""


_ALLOWED: dict[tuple[str, str], Any] = {("numpy", "ndarray"): np.ndarray, ("numpy", "dtype"): _make_dtype}
for _module in ("numpy.core", "numpy._core"):
    _ALLOWED |= {
        (f"{_module}.multiarray", "_reconstruct"): _reconstruct,
        (f"{_module}.multiarray", "scalar"): _scalar,
        (f"{_module}.numeric", "_frombuffer"): _frombuffer,
    }
_ALLOWED |= {
    ("_codecs", "encode"): _latin1,
    ("__builtin__", "bytes"): _empty_bytes,
    ("builtins", "bytes"): _empty_bytes,
}
_CALLABLE = frozenset(id(f) for f in (_make_dtype, _reconstruct, _scalar, _frombuffer, _latin1, _empty_bytes))


def _refuse(what: str) -> Callable[[pickle._Unpickler], None]:
    def load(self: pickle._Unpickler) -> None:
        raise RefusedPickle(f"refused pickle opcode {what}: it builds arbitrary objects")

    return load


class _Unpickler(pickle._Unpickler):
    """Python's unpickler with the calling and building opcodes checked (see the module doc)."""

    dispatch: ClassVar[dict] = dict(pickle._Unpickler.dispatch)

    def find_class(self, module: str, name: str) -> Any:
        try:
            return _ALLOWED[(module, name)]
        except KeyError:
            raise RefusedPickle(f"refused global {module}.{name}: only numpy arrays and plain data") from None

    def persistent_load(self, pid: object) -> Any:
        raise RefusedPickle("refused persistent id")

    def load_reduce(self) -> None:
        args = self.stack.pop()
        function = self.stack[-1]
        if id(function) not in _CALLABLE or not isinstance(args, tuple):
            raise RefusedPickle(f"refused call of {function!r}")
        self.stack[-1] = function(*args)

    def load_build(self) -> None:
        state = self.stack.pop()
        target = self.stack[-1]
        if isinstance(target, np.dtype):
            if not (isinstance(state, tuple) and len(state) == 8 and state[1] in BYTE_ORDERS):
                raise RefusedPickle("refused dtype state")
            if state[:1] + state[2:] != (3, None, None, None, -1, -1, 0):
                raise RefusedPickle("refused dtype state: records, sub-arrays and objects are not accepted")
            target.__setstate__(state)
        elif isinstance(target, np.ndarray) and target.shape == (0,) and target.dtype == np.uint8:
            if not (isinstance(state, tuple) and len(state) == 5 and state[0] == 1 and isinstance(state[3], bool)):
                raise RefusedPickle("refused array state")
            shape, dtype = _shape(state[1]), _plain_dtype(state[2])
            target.__setstate__((1, shape, dtype, state[3], _sized(state[4], shape, dtype)))
        else:
            raise RefusedPickle(f"refused state for {type(target).__name__}")

    dispatch[pickle.REDUCE[0]] = load_reduce
    dispatch[pickle.BUILD[0]] = load_build
    for _code in ("NEWOBJ", "NEWOBJ_EX", "INST", "OBJ", "EXT1", "EXT2", "EXT4"):
        dispatch[getattr(pickle, _code)[0]] = _refuse(_code)


_PLAIN = (str, bytes, int, float, bool, complex, type(None))


def check_plain(value: object) -> object:
    """`value` when it is plain data (see the module doc); RefusedPickle otherwise."""
    pending, seen = [(value, 0)], 0
    while pending:
        item, depth = pending.pop()
        seen += 1
        if seen > MAX_NODES or depth > MAX_DEPTH:
            raise RefusedPickle(f"refused pickle: more than {MAX_NODES} values or deeper than {MAX_DEPTH}")
        if isinstance(item, np.ndarray | np.generic):
            _plain_dtype(item.dtype)
        elif isinstance(item, dict):
            pending.extend((part, depth + 1) for pair in item.items() for part in pair)
        elif isinstance(item, list | tuple):
            pending.extend((part, depth + 1) for part in item)
        elif type(item) not in _PLAIN:
            raise RefusedPickle(f"refused pickle: it holds a {type(item).__name__}")
    return value


def loads(data: bytes) -> object:
    """The plain data a pickle holds; RefusedPickle (one line) for anything else or a malformed stream."""
    try:
        value = _Unpickler(io.BytesIO(data)).load()
    except RefusedPickle:
        raise
    except Exception as error:  # malformed streams fail in many ways; each is one refusal
        raise RefusedPickle(f"malformed pickle ({type(error).__name__}: {error})") from None
    return check_plain(value)
