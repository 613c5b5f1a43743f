"""The closed loop's regular samples, compiled: a run of samples as one C call.

Between two camera events (a frame captured, a frame delivered to the pose estimate)
every sample of :func:`~.closed_loop.run_loop` does the same thing: the reference
("nearest" searches the trajectory from the pose estimate; "timed" and the step test's
fixed reference are given), the high-level controller when it is due, the case C
perturbation, the low-level controller, the plant, the encoders and the odometry.
:class:`CompiledLoop` runs such a segment of samples in one call to machine code.

Where the code comes from.  The sample is *traced*: :func:`~.closed_loop.loop_core`
and :meth:`~wmr_design.runtime.reference.ReferenceSelector.select_rows` run once on
CasADi symbols (the namespace :data:`SX` below, with the runtime objects' state
attributes set to symbols), which gives one sample of one robot as an expression
graph: exactly the operations the floats of the robot PC or the numpy arrays of a
batch go through, each data-dependent choice an ``if_else``.  CasADi's code generator
writes it as C, and a small driver in C (:data:`_DRIVER`) loops it over the samples of
a segment and the robots of a batch (one lane each, the same code for any number of
lanes); the library is compiled once and cached on disk (keyed by its source,
:func:`~wmr_design.models.compiled.shared_library`).  The objects stay the loop's state:
before a segment their state is gathered into one vector per robot, after it written
back, so the camera events, the reference records and a sample run on Python (the
first, while the speed window fills) see what they would have seen.

What varies per robot is an input: the state, the gains (a swarm's candidates), the
plant parameters (a Monte-Carlo run's drawn plant, case B's payload) and the
perturbation; what the trace fixes is the structure and the constants of the
controller, the LLC, the sensors and the model (:meth:`CompiledLoop.key`).
``tests/sim_compiled_test.py`` compares compiled and Python runs on random
configurations, ``tests/sim_batch_test.py`` batched and scalar runs.
"""

from __future__ import annotations

import ctypes
import hashlib
import json
import math
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from ..config.paths import cache_dir
from ..models.compiled import shared_library
from ..runtime.hlc import AFTPD, HLCRecord, FixedPD
from ..runtime.llc import LLCRecord, LowLevelController
from ..runtime.ops import Ops
from ..runtime.reference import Reference, ReferenceSelector

__all__ = ["SX", "CompiledLoop", "RECORDED"]

_PI = math.pi
_TWO_PI = 2.0 * math.pi


def _sx_wrap(a: Any) -> Any:
    w = ca.fmod(a + _PI, _TWO_PI)
    return ca.if_else(w <= 0.0, w + _TWO_PI, w) - _PI


def _sx_wrap_fast(a: Any) -> Any:
    return ca.if_else(ca.logic_and(a > -_PI, a <= _PI), a, _sx_wrap(a))


def _sx_rint(x: Any) -> Any:
    """Round half to even (Python's ``round``, numpy's ``rint``)."""
    r = ca.floor(x + 0.5)
    tie = (r - x) == 0.5
    odd = ca.fmod(r, 2.0) != 0.0
    return ca.if_else(ca.logic_and(tie, odd), r - 1.0, r)


def _sx_take(table: Any, i: Any) -> Any:
    """``table[i]``: a balanced tree of ``if_else`` on ``i`` (a range of equal entries is
    one constant); the comparisons of the takes at one index are shared by ``ca.cse``."""
    values = [float(v) for v in table]

    def node(lo: int, hi: int) -> Any:
        if all(v == values[lo] for v in values[lo:hi]):
            return ca.SX(values[lo])
        mid = (lo + hi) // 2
        return ca.if_else(i < mid - 0.5, node(lo, mid), node(mid, hi))

    return node(0, len(values))


#: The runtime classes' arithmetic on CasADi SX symbols (a data-dependent choice is an
#: ``if_else``; ``any`` is True, so the general branch of every test is traced).
SX = Ops("casadi", cos=ca.cos, sin=ca.sin, atan2=ca.atan2, floor=ca.floor, sqrt=ca.sqrt,
         where=ca.if_else, clip=lambda x, lo, hi: ca.fmin(ca.fmax(x, lo), hi),
         maximum=ca.fmax, minimum=ca.fmin, wrap=_sx_wrap, wrap_fast=_sx_wrap_fast,
         rint=_sx_rint, asfloat=lambda x: x, any=lambda c: True, take=_sx_take)

#: The series a compiled sample records, in the order of ``run_loop``'s names (``t`` is
#: the loop's), then the six gains (NaN on a sample without the HLC).
RECORDED = ("x", "y", "theta", "x_hat", "y_hat", "theta_hat", "x_d", "y_d", "theta_d",
            "omega_l", "omega_r", "n_l", "n_r", "pwm_l", "pwm_r", "v", "omega", "k",
            "kp_x", "kp_y", "kp_theta", "kd_x", "kd_y", "kd_theta")

#: Per-sample inputs: the case C perturbation and a given reference (x, y, theta, v, omega).
_N_U = 6
#: Locals carried from sample to sample: v_cmd, omega_cmd, N_l, N_r, the fusion weight.
_N_LOCALS = 5


@contextmanager
def _tracing() -> Iterator[None]:
    """SX as the runtime classes need it while they are traced: ``a | b`` and ``a & b``
    (the classes combine comparisons with them), and no simplification on the fly, so the
    graph holds the operations as written (CasADi would fold ``(x * a) * b`` into
    ``x * (a b)`` and ``x * (1 / y)`` into ``x / y``, which round differently: the
    compiled loop is then the Python loop bit for bit)."""
    ops = {"__or__": ca.logic_or, "__ror__": ca.logic_or, "__and__": ca.logic_and,
           "__rand__": ca.logic_and}
    for name, fn in ops.items():
        setattr(ca.SX, name, lambda a, b, fn=fn: fn(a, b))
    simplify = ca.GlobalOptions.getSimplificationOnTheFly()
    ca.GlobalOptions.setSimplificationOnTheFly(False)
    try:
        yield
    finally:
        ca.GlobalOptions.setSimplificationOnTheFly(simplify)
        for name in ops:
            delattr(ca.SX, name)


def _pds(hlc: Any) -> list[Any]:
    """The three PD loops of a fixed-gain or AFT-PD controller."""
    if isinstance(hlc, AFTPD):
        return [loop.pd for loop in (hlc.loop_x, hlc.loop_y, hlc.loop_theta)]
    return [hlc.pd_x, hlc.pd_y, hlc.pd_theta]


def _hlc_objects(hlc: Any) -> list[Any]:
    """The objects of ``hlc`` whose arithmetic (``ops``) the trace replaces."""
    objs = [hlc, hlc.fusion, *_pds(hlc)]
    if isinstance(hlc, AFTPD):
        objs += [hlc.loop_x, hlc.loop_y, hlc.loop_theta]
    return objs


def _hlc_slots(hlc: Any) -> list[tuple[Any, Any]]:
    out: list[tuple[Any, Any]] = [(hlc, "max_angular_velocity")]
    for pd in _pds(hlc):
        out += [(pd, "previous"), (pd, "kp"), (pd, "kd"), (pd, "_inv_dt")]
    if isinstance(hlc, AFTPD):
        for loop in (hlc.loop_x, hlc.loop_y, hlc.loop_theta):
            out += [(loop, name) for name in ("kp", "kd", "u_p", "u_d")]
            # design parameters (gain range, input scales, LS target): inputs, so a sweep
            # of them runs one compiled trace
            out += [(loop, name) for name in ("kp_table", "kd_table", "gain_low", "gain_high",
                                              "_inv_es", "_inv_rs", "_inv_tau")]
            for tuner, adapter in ((loop.tuner_p, loop.adapter_p), (loop.tuner_d, loop.adapter_d)):
                out += [(tuner.centers, i) for i in range(3)]
                if adapter is not None:
                    out += [(adapter, name) for name in ("sign", "gain", "low", "high")]
                    out += [(adapter.rls, "max_variance")]
                    out += [(adapter.rls.theta, i) for i in range(3)]
                    out += [(adapter.rls._p, i) for i in range(6)]
    out += [(hlc.fusion, name) for name in ("k", "k_fixed", "_inv_scale")]
    out += [(hlc.last, name) for name in HLCRecord.__slots__ if name not in ("kp", "kd")]
    out += [(hlc.last.kp, i) for i in range(3)] + [(hlc.last.kd, i) for i in range(3)]
    return out


def _slots(hlc: Any, llc: Any, enc: Any, est: Any) -> list[tuple[Any, Any]]:
    """The state a sample reads and writes, and the controller's design parameters:
    (object, attribute) or (list, index)."""
    out = _hlc_slots(hlc)
    for pi in (llc.pi_left, llc.pi_right, llc.pi_offset):
        out += [(pi, "integral"), (pi, "saturated")]
    out += [(llc.last, name) for name in LLCRecord.__slots__]
    out += [(enc, name) for name in ("angle_l", "angle_r", "prev_l", "prev_r", "count_l",
                                     "count_r")]
    out += [(est, name) for name in ("x", "y", "theta", "_ox", "_oy", "_oth")]
    return out


def _attributes(obj: Any) -> list[str]:
    names: list[str] = []
    for cls in type(obj).__mro__:
        slots = cls.__dict__.get("__slots__", ())
        names += [slots] if isinstance(slots, str) else list(slots)
    return names + sorted(getattr(obj, "__dict__", {}))


#: Attributes a sample does not read (what they set up is an input or traced otherwise):
#: the sources of the inputs (``error_scale`` of ``_inv_es``), reset values, caches, state
#: the trace replaces (the speed window's ring), the off-line PSO-PD's re-tuning state, and
#: in every class the arithmetic and the batch size (a sample is one robot's).
_UNTRACED_ANY = {"ops", "batch"}
_UNTRACED = {
    "PSOPD": {"_initial", "_count", "retunes"},
    "FuzzyTunedPD": {"error_scale", "rate_scale", "_alpha", "_centers0"},
    "Fusion": {"error_scale"},
    "FuzzyGainTuner": {"_cells_key", "_cells"},
    "RecursiveLeastSquares": {"_theta0", "_p0"},
    "WindowSpeed": {"_hist_l", "_hist_r", "_i", "_n", "_scale"},
    "WheelEncoders": {"_k"},
}
#: The reference selector's trace reads only these (the trajectory is an input, the table).
_SELECTOR_CONSTANTS = ("mode", "window", "heading_scale")


def _constants(objects: list[Any], slots: list[tuple[Any, Any]]) -> str:
    """The literal constants a trace holds: every number, flag, string and numeric table of
    the traced objects that is not one of the ``slots`` (the inputs) or :data:`_UNTRACED`,
    by class and name."""
    inputs = {(id(c), key) for c, key in slots}
    lists = {id(c) for c, _ in slots if isinstance(c, list)}
    out = []
    for obj in objects:
        kind = type(obj).__name__
        names = (_SELECTOR_CONSTANTS if isinstance(obj, ReferenceSelector)
                 else _attributes(obj))
        for name in names:
            if ((id(obj), name) in inputs or name in _UNTRACED_ANY or not hasattr(obj, name)
                    or name in _UNTRACED.get(kind, ())):
                continue
            value = getattr(obj, name)
            if isinstance(value, np.ndarray):
                value = hashlib.sha256(np.ascontiguousarray(value).tobytes()).hexdigest()
            elif isinstance(value, (list, tuple)):
                if id(value) in lists:
                    continue
                value = repr([v.tolist() if isinstance(v, np.ndarray) else v for v in value])
            elif not isinstance(value, (bool, int, float, str, type(None))):
                continue                  # another object (walked itself) or settings
            out.append(f"{kind}.{name}={value!r}")
    return "\n".join(out)


def _get(slot: tuple[Any, Any]) -> Any:
    c, key = slot
    return c[key] if isinstance(c, list) else getattr(c, key)


def _set(slot: tuple[Any, Any], value: Any) -> None:
    c, key = slot
    if isinstance(c, list):
        c[key] = value
    else:
        setattr(c, key, value)


_SOURCES: list[str] = []
_MODELS: dict[int, tuple[Any, str]] = {}


def _model_digest(model: Any) -> str:
    """A digest of the model's discrete step (its serialised CasADi Function)."""
    if id(model) not in _MODELS:                 # the model is kept: its id stays its own
        _MODELS[id(model)] = (model, hashlib.sha256(model.step.serialize().encode())
                              .hexdigest())
    return _MODELS[id(model)][1]


def _source_digest() -> str:
    """A digest of the source of the packages a trace runs (runtime, sim, models, config)."""
    if not _SOURCES:
        root = Path(__file__).resolve().parents[1]
        h = hashlib.sha256()
        for folder in ("runtime", "sim", "models", "config"):
            for path in sorted((root / folder).glob("*.py")):
                h.update(path.name.encode() + b"\0" + path.read_bytes())
        _SOURCES.append(h.hexdigest())
    return _SOURCES[0]


def traceable(hlc: Any, llc: Any, enc: Any) -> bool:
    """The loop of these objects can be compiled: a fixed-gain PD (PSO-PD off line) or an
    AFT-PD, the floating-point LLC and the "window" speed estimate."""
    kinds = (type(hlc) in (FixedPD, AFTPD)
             or (type(hlc).__name__ == "PSOPD" and getattr(hlc, "online", None) is None))
    return (kinds and type(llc) is LowLevelController and getattr(enc, "estimator", "")
            == "window")


_DRIVER = """
#include <string.h>
#define NZ {nz}
#define NU {nu}
#define NR {nr}
#define NP {np}
#define NCOL {ncol}
#define IDX {idx}
typedef int (*wmr_sample_t)(const casadi_real**, casadi_real**, casadi_int*, casadi_real*, int);

/* samples k0 .. k1 - 1 of every lane; u and rec hold `stride` samples per lane */
CASADI_SYMBOL_EXPORT int wmr_segment(casadi_int n_lanes, casadi_int k0, casadi_int k1,
    casadi_int stride, casadi_real* z, const casadi_real* u, const casadi_real* active,
    const casadi_real* table, const casadi_real* p, casadi_real* rec, casadi_real* z_next,
    casadi_int* iw, casadi_real* w) {{
  casadi_int lane, k;
  for (lane = 0; lane < n_lanes; ++lane) {{
    casadi_real* zl = z + lane * NZ;
    for (k = k0; k < k1; ++k) {{
      const casadi_real* arg[4];
      casadi_real* res[2];
      wmr_sample_t f = active[k] != 0.0 ? {f1} : {f0};
      arg[0] = zl;
      arg[1] = u + (lane * stride + k) * NU;
      arg[2] = table ? table + ((casadi_int) zl[IDX]) * NCOL : 0;
      arg[3] = p + lane * NP;
      res[0] = z_next;
      res[1] = rec + (lane * stride + k) * NR;
      if (f(arg, res, iw, w, 0)) return 1;
      memcpy(zl, z_next, NZ * sizeof(casadi_real));
    }}
  }}
  return 0;
}}
"""


class _Library:
    """The compiled segment driver of one trace (a shared library), called through ctypes."""

    def __init__(self, path: str, functions: list[str]) -> None:
        lib = ctypes.CDLL(path)
        n_iw = n_w = 1
        for name in functions:
            sizes = [ctypes.c_longlong() for _ in range(4)]
            getattr(lib, f"{name}_work")(*[ctypes.byref(s) for s in sizes])
            n_iw, n_w = max(n_iw, int(sizes[2].value)), max(n_w, int(sizes[3].value))
        self._iw = np.zeros(n_iw, dtype=np.int64)
        self._w = np.zeros(n_w)
        self._call = lib.wmr_segment
        self._call.restype = ctypes.c_int
        self._call.argtypes = [ctypes.c_longlong] * 4 + [ctypes.c_void_p] * 9
        self._lib = lib

    @staticmethod
    def build(fns: list[ca.Function], layout: dict[str, int]) -> str:
        """Compile the sample functions ``fns`` (with and without the HLC) and the driver;
        returns the library's path."""
        f1, f0 = fns[0].name(), fns[-1].name()
        source = _DRIVER.format(f1=f1, f0=f0, **layout)
        path = shared_library(fns, extra_source=source, name=f"{f1}_loop")
        if path is None:
            raise RuntimeError("no working C compiler for the compiled loop")
        return str(path)

    def bind(self, z: np.ndarray, u: np.ndarray, active: np.ndarray, table: np.ndarray | None,
             p: np.ndarray, rec: np.ndarray, z_next: np.ndarray) -> Any:
        """A call ``segment(k0, k1)`` on these (C-contiguous) buffers: ``z`` (lanes, nz),
        ``u`` (lanes, n_steps, nu), ``active`` (n_steps,), ``p`` (lanes, np), ``rec``
        (lanes, n_steps, nr)."""
        lanes, stride = u.shape[0], u.shape[1]
        ptrs: list[Any] = [a.ctypes.data for a in (z, u, active)]
        ptrs.append(None if table is None else table.ctypes.data)
        ptrs += [a.ctypes.data for a in (p, rec, z_next, self._iw, self._w)]
        call = self._call
        buffers = (z, u, active, table, p, rec, z_next)   # kept alive with the call

        def segment(k0: int, k1: int) -> None:
            if call(lanes, k0, k1, stride, *ptrs) != 0:
                raise RuntimeError("the compiled loop reported an error")

        segment.buffers = buffers                           # type: ignore[attr-defined]
        return segment


class CompiledLoop:
    """Segments of :func:`~.closed_loop.run_loop` as one compiled call (module docstring).

    Parameters
    ----------
    hlc, llc, enc, est
        The loop's runtime and sensor objects (floats, or arrays of n with ``batch=n``);
        traced once per :meth:`key`, read and written at every segment.
    reference : ReferenceSelector or Reference
        "nearest" is searched in the compiled sample; "timed" and a fixed reference are
        given to it sample by sample.
    plant : Plant
        Its model is traced; its parameters (one vector per robot) are an input.
    batch : int or None
    held : bool
        The HLC runs every few samples: also trace the sample without it.
    """

    # per process: the loaded library and the slots it reads and writes
    _cache: dict[str, tuple[_Library, list[int], list[int]]] = {}

    def __init__(self, hlc: Any, llc: Any, enc: Any, est: Any, reference: Any,
                 plant: Any, batch: int | None, held: bool) -> None:
        self.hlc, self.llc, self.enc, self.est = hlc, llc, enc, est
        self.batch = batch
        self.lanes = 1 if batch is None else batch
        self.model = plant.model
        self.nx = len(self.model.initial_state(0.0, 0.0, 0.0))
        self.enc_states = tuple(self.model.encoder_states)
        self.speed = enc._speed
        self.window = self.speed.window
        self.selector = (reference if isinstance(reference, ReferenceSelector)
                         and reference.mode == "nearest" else None)
        self.timed = (reference if isinstance(reference, ReferenceSelector)
                      and reference.mode == "timed" else None)
        self.fixed = reference if not isinstance(reference, ReferenceSelector) else None
        self._slots = _slots(hlc, llc, enc, est)
        self._kinds = [_kind(_get(s)) for s in self._slots]
        n_par = plant.function.size1_in(2)
        self._p = np.ascontiguousarray(np.asarray(plant.params, float).reshape(self.lanes, n_par))
        self._ref0 = _N_LOCALS + self.nx
        self._sel0 = self._ref0 + 5
        self._slot0 = self._sel0 + 2
        self._hist0 = self._slot0 + len(self._slots)
        self.nz = self._hist0 + 2 * self.window
        self.table = (None if self.selector is None
                      else np.ascontiguousarray(self.selector.window_table()))
        key = self.key(held)
        if key not in self._cache:
            self._cache[key] = self._load(key, held)
        self._lib, read, written = self._cache[key]
        self._read = [(self._slot0 + i, self._slots[i]) for i in read]
        self._written = [(self._slot0 + i, self._slots[i], self._kinds[i]) for i in written]
        # the pose estimate: the camera events between segments read and write it
        self._live_read = [entry for entry in self._read if entry[1][0] is est]
        self._live_written = [entry for entry in self._written if entry[1][0] is est]
        self._z = np.zeros((self.lanes, self.nz))
        self._z_next = np.zeros(self.nz)

    def key(self, held: bool) -> str:
        """What the trace depends on: the classes and literal constants of the traced objects
        (:func:`_constants`: not the state and the design parameters, which are inputs), the
        model's step, the reference mode, ``held`` and the state layout."""
        mode = ("nearest" if self.selector is not None else
                "timed" if self.timed is not None else "fixed")
        objects = self._objects() + self._parts()
        parts = [" ".join(type(o).__name__ for o in objects), _constants(objects, self._slots),
                 mode, str(bool(held)), _model_digest(self.model), str(self.nz)]
        return "\n".join(parts)

    def _parts(self) -> list[Any]:
        """The traced objects that keep no ``ops`` of their own."""
        parts: list[Any] = [self.speed, self.hlc.last, self.llc.last]
        if self.hlc.fusion.tuner is not None:
            parts.append(self.hlc.fusion.tuner)
        if isinstance(self.hlc, AFTPD):
            for loop in (self.hlc.loop_x, self.hlc.loop_y, self.hlc.loop_theta):
                parts += [loop.tuner_p, loop.tuner_d]
                for adapter in (loop.adapter_p, loop.adapter_d):
                    if adapter is not None:
                        parts += [adapter, adapter.rls]
        if self.selector is not None:
            parts.append(self.selector)
        return parts

    def _load(self, key: str, held: bool) -> tuple[_Library, list[int], list[int]]:
        """The compiled trace of ``key``: from the disk cache (keyed also by the package's
        source, so a changed class is traced again), else traced, compiled and stored."""
        digest = hashlib.sha256((key + _source_digest()).encode()).hexdigest()[:20]
        entry = cache_dir() / f"loop_{digest}.json"
        try:
            meta = json.loads(entry.read_text())
            if Path(meta["library"]).exists():
                return _Library(meta["library"], meta["functions"]), meta["read"], meta["written"]
        except (OSError, ValueError, KeyError):
            pass
        fns, layout, read, written = self._trace(held)
        path = _Library.build(fns, layout)
        meta = {"library": path, "functions": [f.name() for f in fns], "read": read,
                "written": written, "key": key}
        entry.parent.mkdir(parents=True, exist_ok=True)
        partial = entry.with_suffix(f".{os.getpid()}.tmp")
        partial.write_text(json.dumps(meta))
        os.replace(partial, entry)                     # atomic: never a half-written entry
        return _Library(path, meta["functions"]), read, written

    def _objects(self) -> list[Any]:
        llc = self.llc
        return (_hlc_objects(self.hlc) + [llc, llc.pi_left, llc.pi_right, llc.pi_offset,
                                          self.enc, self.est])

    def _trace(self, held: bool) -> tuple[list[ca.Function], dict[str, int], list[int],
                                          list[int]]:
        from .closed_loop import loop_core

        model = self.model
        objs = self._objects()
        saved_ops = [o.ops for o in objs]
        saved = [_get(s) for s in self._slots]
        speed = self.speed
        saved_speed = (list(speed._hist_l), list(speed._hist_r), speed._i, speed._n,
                       speed._scale)
        ns, w, nx = len(self._slots), self.window, self.nx
        n_col = len(ReferenceSelector.WINDOW_COLUMNS)
        fns = []
        read: set[int] = set()
        written: set[int] = set()
        try:
            for active in ((True, False) if held else (True,)):
                z = ca.SX.sym("z", self.nz)
                u = ca.SX.sym("u", _N_U)
                win = ca.SX.sym("win", (self.window_rows() * n_col) if self.selector else 1)
                p = ca.SX.sym("p", self._p.shape[1])
                for o in objs:
                    o.ops = SX
                for i, s in enumerate(self._slots):
                    _set(s, z[self._slot0 + i])
                h0 = self._hist0
                speed._hist_l = [z[h0 + j] for j in range(w)]      # oldest first: ring at 0
                speed._hist_r = [z[h0 + w + j] for j in range(w)]
                speed._i = 0
                speed._n = speed.window                            # the window is full
                speed._scale = speed.rad_per_count / (speed.window * speed.dt)
                state = z[_N_LOCALS:_N_LOCALS + nx]
                r0 = self._ref0
                ref = Reference._make([z[r0], z[r0 + 1], z[r0 + 2], z[r0 + 3], z[r0 + 4], -1])
                index, finished = z[self._sel0], z[self._sel0 + 1]
                est = self.est
                pose = (est.x, est.y, est.theta)
                with _tracing():
                    if active:
                        if self.selector is not None:
                            rows = [[win[m * n_col + c] for c in range(n_col)]
                                    for m in range(self.window_rows())]
                            ref, index, finished = self.selector.select_rows(rows, index, pose,
                                                                             SX)
                        else:
                            ref = Reference._make([u[1], u[2], u[3], u[4], u[5], -1])
                    rec = [state[0], state[1], state[2], pose[0], pose[1], pose[2], ref.x,
                           ref.y, ref.theta, state[3], state[4], z[2], z[3]]

                    def plant(x: Any, uu: Any, p: Any = p) -> Any:
                        return model.step(x, ca.vertcat(*uu), p)

                    core = loop_core(self.hlc, self.llc, plant, self.enc, est,
                                     *self.enc_states)
                    v, om, w_app, pl, pr, x_next, n_l, n_r, k_f = core(
                        active, pose, ref, u[0], z[0], z[1], z[2], z[3], state, z[4])
                rec += [pl, pr, v, w_app, k_f]
                last = self.hlc.last
                rec += (list(last.kp) + list(last.kd)) if active else [ca.SX(math.nan)] * 6
                out = [v, om, n_l, n_r, k_f] + [x_next[j] for j in range(nx)]
                out += [ref.x, ref.y, ref.theta, ref.v, ref.omega, index, finished]
                out += [_get(s) for s in self._slots]
                # the rings advanced by one: oldest first again
                hl, hr = speed._hist_l, speed._hist_r
                out += hl[1:] + hl[:1] + hr[1:] + hr[:1]
                z_next = ca.vertcat(*[ca.SX(o) for o in out])
                rec_out = ca.vertcat(*[ca.SX(r) for r in rec])
                used = {v.name() for v in ca.symvar(ca.vertcat(z_next, rec_out))}
                for i in range(ns):
                    zi = z[self._slot0 + i]
                    if zi.name() in used:
                        read.add(i)
                    if not ca.is_equal(z_next[self._slot0 + i], zi):
                        written.add(i)
                name = f"wmr_sample_{int(active)}"
                with _tracing():                    # cse rebuilds nodes: as traced
                    shared = ca.cse(ca.vertcat(z_next, rec_out))
                fns.append(ca.Function(name, [z, u, win, p],
                                       [shared[:self.nz], shared[self.nz:]]))
        finally:
            for o, ops in zip(objs, saved_ops):
                o.ops = ops
            for s, value in zip(self._slots, saved):
                _set(s, value)
            (speed._hist_l, speed._hist_r, speed._i, speed._n,
             speed._scale) = saved_speed
        layout = {"nz": self.nz, "nu": _N_U, "nr": len(RECORDED), "np": self._p.shape[1],
                  "ncol": n_col, "idx": self._sel0}
        return fns, layout, sorted(read), sorted(written)

    def window_rows(self) -> int:
        """Rows of the trajectory table a "nearest" sample searches."""
        return self.selector.window if self.selector is not None else 0

    def ready(self, k: int) -> bool:
        """Sample ``k`` can run compiled (not the first; the speed window is full)."""
        return k > 0 and self.speed._n >= self.window and all(
            pd.previous is not None for pd in _pds(self.hlc))

    def prepare(self, n_steps: int, active: np.ndarray, pert: Any) -> None:
        """Buffers for a run of ``n_steps`` samples: the HLC's samples (1.0 where it runs) and
        the perturbation of each sample ((n_steps,) or (n_steps, lanes))."""
        lanes = self.lanes
        u = np.zeros((lanes, n_steps, _N_U))
        perturbation = np.asarray(pert, dtype=float)[:n_steps]
        u[:, :, 0] = perturbation if perturbation.ndim == 1 else perturbation.T
        if self.fixed is not None:
            f = self.fixed
            u[:, :, 1:] = (f.x, f.y, f.theta, f.v, f.omega)
        self._u = u
        self._active = np.ascontiguousarray(active, dtype=float)
        self.records = np.full((lanes, n_steps, len(RECORDED)), math.nan)
        self.compiled_steps = np.zeros(n_steps, dtype=bool)
        self._segment = self._lib.bind(self._z, u, self._active, self.table, self._p,
                                       self.records, self._z_next)
        self._stale = True

    def run(self, k0: int, k1: int, ref: Any, dt: float, local: tuple[Any, ...],
            state: Any) -> tuple[Any, tuple[Any, ...], Any]:
        """Samples ``k0 .. k1 - 1`` (their records go to :attr:`records`).

        Parameters
        ----------
        ref : Reference
            The reference held from the last HLC sample.
        dt : float
            T_s (the time of a "timed" reference).
        local : tuple
            ``(v_cmd, omega_cmd, n_l, n_r, k_fusion)`` before sample k0.
        state : ndarray
            The plant state before sample k0 ((n_x,) or (n_x, n)).

        Returns
        -------
        ref, local, state
            After sample k1 - 1.  The objects' state that only samples read (the
            controllers', the speed window's) stays in the compiled state until
            :meth:`flush`; the pose estimate, which the camera events change, is
            written back at once.
        """
        z = self._z
        for j, value in enumerate(local):
            z[:, j] = value
        z[:, _N_LOCALS:_N_LOCALS + self.nx] = np.asarray(state).T
        z[:, self._ref0:self._ref0 + 5] = np.asarray(ref[:5], dtype=float).T
        if self.timed is not None:                      # the references of the HLC's samples
            u = self._u
            for k in (k0 + np.flatnonzero(self._active[k0:k1])).tolist():
                r = self.timed.select(None, k * dt)
                u[:, k, 1:] = (r.x, r.y, r.theta, r.v, r.omega)
                ref = r
        if self._stale:                    # a sample ran on the objects: gather them all
            self._gather(self._read)
            self._stale = False
        else:
            self._gather(self._live_read)
        self._segment(k0, k1)
        self.compiled_steps[k0:k1] = True
        scalar = self.batch is None
        row = z[0].tolist() if scalar else None
        for col, slot, kind in self._live_written:
            _set(slot, kind(row[col]) if scalar else z[:, col].copy())   # type: ignore[index]
        if scalar:
            local = tuple(row[:_N_LOCALS])                                 # type: ignore[index]
            state = z[0, _N_LOCALS:_N_LOCALS + self.nx].copy()
        else:
            local = tuple(z[:, j].copy() for j in range(_N_LOCALS))
            state = np.ascontiguousarray(z[:, _N_LOCALS:_N_LOCALS + self.nx].T)
        return self._reference(z, ref), local, state

    def _gather(self, slots: list[tuple[int, tuple[Any, Any]]]) -> None:
        z = self._z
        if self.selector is not None:
            z[:, self._sel0] = self.selector.index
            z[:, self._sel0 + 1] = self.selector.finished
        for col, (c, key) in slots:
            z[:, col] = c[key] if type(c) is list else getattr(c, key)
        if slots is self._read:
            h0, w, sp = self._hist0, self.window, self.speed
            i0 = sp._i
            for j in range(w):                              # oldest first
                z[:, h0 + j] = sp._hist_l[(i0 + j) % w]
                z[:, h0 + w + j] = sp._hist_r[(i0 + j) % w]

    def flush(self) -> None:
        """Write the compiled state back into the objects (before a sample runs on them, and
        at the end of the run)."""
        if self._stale:
            return
        z = self._z
        scalar = self.batch is None
        if scalar:
            row = z[0].tolist()
            for col, slot, kind in self._written:
                _set(slot, kind(row[col]))
            column = row.__getitem__
        else:
            for col, slot, kind in self._written:
                _set(slot, z[:, col] != 0.0 if kind is bool else z[:, col].copy())

            def column(i: int) -> Any:
                return z[:, i].copy()
        h0, w, sp = self._hist0, self.window, self.speed
        sp._hist_l = [column(h0 + j) for j in range(w)]        # oldest first: ring at 0
        sp._hist_r = [column(h0 + w + j) for j in range(w)]
        sp._i = 0
        self._stale = True

    def _reference(self, z: np.ndarray, ref: Any) -> Any:
        """The reference held after a segment (the selector's index written back)."""
        if self.timed is not None:
            return ref
        scalar = self.batch is None
        index = ref.index
        if self.selector is not None:
            sel: Any = self.selector
            if scalar:
                sel.index = int(z[0, self._sel0])
                sel.finished = bool(z[0, self._sel0 + 1] != 0.0)
            else:
                sel.index = z[:, self._sel0].astype(np.intp)
                sel.finished = z[:, self._sel0 + 1] != 0.0
            index = sel.index
        r0 = self._ref0
        if scalar:
            return Reference._make(z[0, r0:r0 + 5].tolist() + [index])
        return Reference._make([z[:, r0 + j].copy() for j in range(5)] + [index])


def _kind(value: Any) -> Any:
    """How a slot's value is written back: ``bool``, ``int`` or ``float`` for one robot
    (the runtime's own types), ``bool`` or ``float`` (an array) for a batch."""
    if isinstance(value, np.ndarray):
        return bool if value.dtype == bool else float
    if isinstance(value, (bool, np.bool_)):
        return bool
    if isinstance(value, int):
        return int
    return float
