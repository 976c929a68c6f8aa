"""Fingerprints of Python laws: what a study records of a law registered from Python.

A sweep folder keeps each law's identity with its runs (name, parameter values and a
version); a resumed or merged sweep whose law's identity differs from its records' is refused.
The built-in laws' version is the crate's; a Python law's is :func:`fingerprint` of the
function given to :func:`shepherd.register_controller` (the law, or the factory), taken each
time a study starts, so that a change made since shows.

What is hashed (SHA-256, the first 16 hex digits kept), recursively:

* a function: its code object (byte code, constants without the docstring, names,
  argument counts and flags, nested functions' code), its defaults and keyword defaults,
  the values in its closure, and the module-level globals its code names (its own module's
  ``__globals__``): their values as below;
* numbers, strings, bytes, ``None``, tuples, lists, sets, dicts and numpy arrays (dtype,
  shape, bytes): their values;
* ``functools.partial``: its function, arguments and keywords; a bound method: its function
  and its object; an object with ``__dict__``: its type's name, its attributes and, if it is
  callable, its ``__call__``;
* a module, a class, or a function written in C (``np.hypot``): its name only.

What cannot be seen: the contents of a module the law reads through (``config.K``: only the
name ``config``), the state of objects without ``__dict__`` other than the kinds above,
files, environment variables or random state the law reads, and what changes inside
compiled code. A function's name, its line numbers, its comments and its docstring are left
out (they do not change what it computes). Byte code differs between Python versions, so a
law's fingerprint does too.
"""

from __future__ import annotations

import functools
import hashlib
import types
from typing import Any, Callable, Set

#: How deep the walk goes through objects that hold objects (a cycle is cut where it closes).
_MAX_DEPTH = 24


def fingerprint(law: Callable[..., Any], *extra: Any) -> str:
    """The fingerprint of ``law`` (and of ``extra`` values that also decide what it does):
    ``"python 1a2b3c4d5e6f7a8b"``."""
    h = hashlib.sha256()
    walk = _Walk(h)
    walk.feed(law, 0)
    for x in extra:
        walk.feed(x, 0)
    return "python " + h.hexdigest()[:16]


class _Walk:
    def __init__(self, h: Any) -> None:
        self.h = h
        self.seen: Set[int] = set()

    def put(self, *parts: Any) -> None:
        for p in parts:
            b = p if isinstance(p, bytes) else str(p).encode("utf-8", "surrogatepass")
            self.h.update(len(b).to_bytes(8, "little"))
            self.h.update(b)

    def feed(self, x: Any, depth: int) -> None:
        if depth > _MAX_DEPTH:
            self.put("deep")
            return
        if x is None or isinstance(x, (bool, int, float, complex, str)):
            self.put(type(x).__name__, repr(x))
            return
        if isinstance(x, (bytes, bytearray)):
            self.put("bytes", bytes(x))
            return
        try:
            import numpy as np

            if isinstance(x, np.ndarray):
                self.put("ndarray", x.dtype.str, x.shape, np.ascontiguousarray(x).tobytes())
                return
            if isinstance(x, np.generic):
                self.feed(x.item(), depth)
                return
        except ImportError:  # pragma: no cover - numpy is a dependency
            pass
        if isinstance(x, types.ModuleType):
            self.put("module", x.__name__)
            return
        if isinstance(x, type):
            self.put("class", getattr(x, "__module__", ""), x.__qualname__)
            return
        if isinstance(x, (types.BuiltinFunctionType, types.BuiltinMethodType)) or (
            callable(x) and type(x).__name__ == "ufunc"
        ):
            self.put("builtin", getattr(x, "__module__", "") or "", getattr(x, "__qualname__", repr(type(x))))
            return
        # Only a cycle is cut (an object met again on the path to itself): equal structures
        # give equal fingerprints whichever objects happen to be shared.
        if id(x) in self.seen:
            self.put("cycle")
            return
        self.seen.add(id(x))
        try:
            self.compound(x, depth)
        finally:
            self.seen.discard(id(x))

    def compound(self, x: Any, depth: int) -> None:
        if isinstance(x, types.FunctionType):
            self.function(x, depth)
        elif isinstance(x, types.CodeType):
            self.code(x, None, depth)
        elif isinstance(x, types.MethodType):
            self.put("method")
            self.feed(x.__func__, depth + 1)
            self.feed(x.__self__, depth + 1)
        elif isinstance(x, functools.partial):
            self.put("partial")
            self.feed(x.func, depth + 1)
            self.feed(x.args, depth + 1)
            self.feed(x.keywords, depth + 1)
        elif isinstance(x, (tuple, list)):
            self.put(type(x).__name__, len(x))
            for v in x:
                self.feed(v, depth + 1)
        elif isinstance(x, (set, frozenset)):
            self.put(type(x).__name__, len(x))
            for v in sorted(x, key=repr):
                self.feed(v, depth + 1)
        elif isinstance(x, dict):
            self.put("dict", len(x))
            for k in sorted(x, key=repr):
                self.feed(k, depth + 1)
                self.feed(x[k], depth + 1)
        else:
            t = type(x)
            self.put("object", t.__module__, t.__qualname__)
            attrs = getattr(x, "__dict__", None)
            if isinstance(attrs, dict):
                self.feed(attrs, depth + 1)
            call = getattr(t, "__call__", None)
            if isinstance(call, types.FunctionType):
                self.feed(call, depth + 1)

    def function(self, f: types.FunctionType, depth: int) -> None:
        self.put("function")
        self.code(f.__code__, f.__doc__, depth)
        self.feed(f.__defaults__, depth + 1)
        self.feed(f.__kwdefaults__, depth + 1)
        for cell in f.__closure__ or ():
            try:
                self.feed(cell.cell_contents, depth + 1)
            except ValueError:  # an empty cell
                self.put("empty")
        g = f.__globals__
        for name in sorted(_names(f.__code__)):
            if name in g:
                self.put("global", name)
                self.feed(g[name], depth + 1)

    def code(self, c: types.CodeType, doc: Any, depth: int) -> None:
        consts = list(c.co_consts)
        if doc is not None and consts and consts[0] == doc:
            # Where a function without a docstring has None (CPython up to 3.12 at least).
            consts[0] = None
        self.put(
            "code",
            c.co_argcount,
            c.co_posonlyargcount,
            c.co_kwonlyargcount,
            c.co_flags,
            c.co_code,
            c.co_names,
            c.co_varnames,
            c.co_freevars,
            c.co_cellvars,
        )
        for k in consts:
            if isinstance(k, types.CodeType):
                self.code(k, None, depth + 1)
            else:
                self.feed(k, depth + 1)


def _names(c: types.CodeType) -> Set[str]:
    """The global names a code object and the code nested in it may read."""
    out = set(c.co_names)
    for k in c.co_consts:
        if isinstance(k, types.CodeType):
            out |= _names(k)
    return out
