"""Compiled fast path for CasADi Functions (the robot's discrete step).

Calling an SX Function from Python costs tens of microseconds, most of it in
argument conversion and the CasADi virtual machine.  The simulator calls the
robot's ``step`` 20 000 times per simulated 20 s, so two faster paths exist:

- :func:`compile_function`: C code from CasADi's code generator, compiled with
  the system C compiler (``$CC``, else ``cc``/``gcc``) into a shared library
  loaded by :func:`casadi.external`.  Same signature and ``.map`` as the
  original, the machine code replaces the virtual machine;
- :class:`FastStepper`: the same shared library called directly through
  :mod:`ctypes` with preallocated buffers, skipping CasADi's Python layer; its
  :meth:`FastStepper.lanes` steps any number of robots in one call (a C loop over
  them in the same library, so a swarm of any size needs no other compiled code).

Libraries are cached under the user cache directory (``$WMR_DESIGN_CACHE``,
else ``$XDG_CACHE_HOME/wmr-design``, else ``~/.cache/wmr-design``), keyed by a
hash of the generated C code, so a changed model is recompiled and an
unchanged one is loaded at once.  Without a working compiler both fall back to
the plain Function and say so with a :class:`RuntimeWarning`.

The benchmarks ``tests/robot_model_test.py::test_benchmark_*`` measure the
paths (``python3 -m pytest -m benchmark --benchmark-enable tests/robot_model_test.py``).
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
import warnings
from pathlib import Path

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from ..config.paths import cache_dir

__all__ = ["cache_dir", "write_c", "shared_library", "compile_function", "FastStepper"]


def _compiler() -> str | None:
    for name in (os.environ.get("CC"), "cc", "gcc"):
        if name and shutil.which(name):
            return name
    return None


#: How a library is built.  ``-Bsymbolic``: a call inside the library to one of its own
#: functions stays inside it (the robot's step is named ``step``, as is a function of the C
#: library that the loader would otherwise bind the call to).
_FLAGS = ("-O2", "-fPIC", "-shared", "-Wl,-Bsymbolic")


def write_c(fn: ca.Function, directory: str | Path, basename: str | None = None) -> Path:
    """Generate ``fn`` as C (``BASENAME.c`` and its header ``BASENAME.h``) in ``directory``.

    The code is CasADi's (``casadi_real`` = double); the entry point is
    ``int NAME(const casadi_real** arg, casadi_real** res, casadi_int* iw,
    casadi_real* w, int mem)`` with ``NAME_work`` giving the work sizes.  Returns
    the path of the C file.
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    basename = basename or fn.name()
    gen = ca.CodeGenerator(f"{basename}.c", {"with_header": True})
    gen.add(fn)
    gen.generate(str(directory) + os.sep)
    return directory / f"{basename}.c"


def shared_library(fn: ca.Function | list[ca.Function], extra_source: str = "",
                   name: str | None = None) -> Path | None:
    """Compile ``fn`` (one Function or several, in one library) to a cached shared library;
    ``None`` if no compiler works.

    ``extra_source`` is C appended to the generated code (it may call the generated
    functions); ``name`` names the library (default: the first function's).  The C code
    is generated in a temporary directory; the library is built under a temporary name in
    the cache and renamed into place (atomic), so concurrent processes never load a
    half-written file.
    """
    cc = _compiler()
    if cc is None:
        return None
    fns = fn if isinstance(fn, list) else [fn]
    name = name or fns[0].name()
    with tempfile.TemporaryDirectory() as tmp:
        gen = ca.CodeGenerator(f"{name}.c", {"with_header": False})
        for f in fns:
            gen.add(f)
        gen.generate(tmp + os.sep)
        source = Path(tmp) / f"{name}.c"
        if extra_source:
            with open(source, "a", encoding="utf-8") as out:
                out.write(extra_source)
        digest = hashlib.sha256(source.read_bytes() + " ".join(_FLAGS).encode()).hexdigest()[:16]
        target_dir = cache_dir()
        target = target_dir / f"{name}_{digest}.so"
        if target.exists():
            return target
        target_dir.mkdir(parents=True, exist_ok=True)
        fd, partial = tempfile.mkstemp(dir=target_dir, suffix=".so.tmp")
        os.close(fd)
        try:
            proc = subprocess.run([cc, *_FLAGS, str(source), "-o", partial],
                                  capture_output=True, text=True, timeout=600, check=False)
            if proc.returncode != 0:
                warnings.warn(f"compiling {name} with {cc} failed: "
                              f"{proc.stderr.strip()[:500]}",
                              RuntimeWarning, stacklevel=3)
                return None
            os.replace(partial, target)
        finally:
            Path(partial).unlink(missing_ok=True)
    return target


def compile_function(fn: ca.Function) -> ca.Function:
    """``fn`` as compiled code (:func:`casadi.external`), or ``fn`` itself without a compiler."""
    lib = shared_library(fn)
    if lib is None:
        warnings.warn(f"no working C compiler: using the uncompiled CasADi Function "
                      f"{fn.name()!r} (slower); install gcc or set $CC", RuntimeWarning,
                      stacklevel=2)
        return fn
    return ca.external(fn.name(), str(lib))


_LANES = """
/* {name} over n lanes: input k of lane i at arg[k] + i * (its size), output 0 likewise */
CASADI_SYMBOL_EXPORT int {name}_lanes(casadi_int n, const casadi_real** arg, casadi_real* res,
    casadi_int* iw, casadi_real* w) {{
  static const casadi_int size[{n_in}] = {{{sizes}}};
  const casadi_real* a[{n_arg}];
  casadi_real* r[{n_res}];
  casadi_int i, k;
  for (k = 0; k < {n_res}; ++k) r[k] = 0;
  for (k = 0; k < {n_arg}; ++k) a[k] = 0;
  for (i = 0; i < n; ++i) {{
    for (k = 0; k < {n_in}; ++k) a[k] = arg[k] + i * size[k];
    r[0] = res + i * {n_out};
    if ({name}(a, r, iw, w, 0)) return 1;
  }}
  return 0;
}}
"""


class FastStepper:
    """Call a dense CasADi Function ``fn(a_0, ..., a_k) -> r_0`` through ctypes.

    ``stepper(x, u, p)`` returns a new numpy array equal to
    ``np.asarray(fn(x, u, p)).ravel()``; ``stepper.lanes(n, x, u, p)`` evaluates it
    for n lanes laid out one after the other (the same machine code for each lane as
    the single call, so the same numbers).  Inputs and the first output must be
    dense column vectors (true of the robot's ``step``).

    One stepper owns one set of buffers: it is not thread-safe (make one per
    thread or process).

    Attributes
    ----------
    compiled : bool
        False when no compiler was available and calls go to ``fn`` itself.
    """

    def __init__(self, fn: ca.Function) -> None:
        self._fn = fn
        self._n_in = fn.n_in()
        self._maps: dict[int, ca.Function] = {}      # without a compiler: fn mapped over n
        for k in range(fn.n_in()):
            if not fn.sparsity_in(k).is_dense() or fn.size2_in(k) != 1:
                raise ValueError(f"FastStepper: input {fn.name_in(k)} of {fn.name()} must be a "
                                 "dense column vector")
        n_arg, n_res = max(fn.sz_arg(), 1), max(fn.sz_res(), 1)
        driver = _LANES.format(name=fn.name(), n_in=fn.n_in(), n_arg=n_arg, n_res=n_res,
                               n_out=fn.size1_out(0),
                               sizes=", ".join(str(fn.size1_in(k)) for k in range(fn.n_in())))
        lib_path = shared_library(fn, extra_source=driver)
        self.compiled = lib_path is not None
        if not self.compiled:
            warnings.warn(f"no working C compiler: FastStepper calls the CasADi Function "
                          f"{fn.name()!r} (slower)", RuntimeWarning, stacklevel=2)
            return
        lib = ctypes.CDLL(str(lib_path))
        work = getattr(lib, f"{fn.name()}_work")
        sizes = [ctypes.c_longlong() for _ in range(4)]
        work(*[ctypes.byref(s) for s in sizes])
        n_arg, n_res, n_iw, n_w = (max(int(s.value), 1) for s in sizes)
        self._inputs = [np.zeros(fn.size1_in(k)) for k in range(fn.n_in())]
        self._output = np.zeros(fn.size1_out(0))
        self._iw = np.zeros(n_iw, dtype=np.int64)
        self._w = np.zeros(n_w)
        arg = (ctypes.c_void_p * n_arg)(*[a.ctypes.data for a in self._inputs])
        res = (ctypes.c_void_p * n_res)(self._output.ctypes.data)
        self._call = getattr(lib, fn.name())
        self._call.restype = ctypes.c_int
        work_ptrs = (self._iw.ctypes.data_as(ctypes.c_void_p),
                     self._w.ctypes.data_as(ctypes.c_void_p))
        self._args = (arg, res, *work_ptrs, ctypes.c_int(0))
        self._lanes = lib[f"{fn.name()}_lanes"]
        self._lanes.restype = ctypes.c_int
        self._lanes.argtypes = [ctypes.c_longlong, ctypes.c_void_p, ctypes.c_void_p,
                                ctypes.c_void_p, ctypes.c_void_p]
        self._lane_arg = (ctypes.c_void_p * fn.n_in())()
        self._work_ptrs = work_ptrs
        self._lib = lib  # keep the library loaded as long as the buffers point into it

    def __call__(self, *inputs: ArrayLike) -> np.ndarray:
        if len(inputs) != self._n_in:
            raise ValueError(f"{self._fn.name()}: expected {self._n_in} inputs, "
                             f"got {len(inputs)}")
        if not self.compiled:
            return np.asarray(self._fn(*inputs), dtype=float).ravel()
        for buf, value in zip(self._inputs, inputs):
            buf[:] = value
        if self._call(*self._args) != 0:
            raise RuntimeError(f"{self._fn.name()}: the compiled function reported an error")
        return self._output.copy()

    def lanes(self, n: int, *inputs: np.ndarray) -> np.ndarray:
        """``fn`` on ``n`` lanes at once: input k is ``n`` of its vectors one after the other
        (a float64 array of n times its size); returns the n outputs likewise.

        Raises
        ------
        ValueError
            On a wrong number or size of inputs.
        """
        fn = self._fn
        if len(inputs) != self._n_in:
            raise ValueError(f"{fn.name()}: expected {self._n_in} inputs, got {len(inputs)}")
        flat = [np.ascontiguousarray(a, dtype=float).ravel() for a in inputs]
        for k, a in enumerate(flat):
            if a.size != n * fn.size1_in(k):
                raise ValueError(f"{fn.name()}: input {fn.name_in(k)} of {n} lanes: expected "
                                 f"{n * fn.size1_in(k)} values, got {a.size}")
        if not self.compiled:
            if n not in self._maps:
                self._maps[n] = fn.map(n)
            cols = [a.reshape(n, fn.size1_in(k)).T for k, a in enumerate(flat)]
            return np.asarray(self._maps[n](*cols), dtype=float).T.ravel()
        out = np.empty(n * fn.size1_out(0))
        arg = self._lane_arg
        for k, a in enumerate(flat):
            arg[k] = a.ctypes.data
        if self._lanes(n, arg, out.ctypes.data, *self._work_ptrs) != 0:
            raise RuntimeError(f"{fn.name()}: the compiled function reported an error")
        return out
