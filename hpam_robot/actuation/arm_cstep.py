"""An optional compiled inner loop for :meth:`MuscleBank.step` (used by :class:`~.arm.Arm`).

The arm's bare ``mj_step`` costs ~6 us, and the bank's per-step numpy lookup (~14 small numpy
calls) ~10 us, so the numpy layer alone runs at ~0.36 of bare speed. :class:`CompiledStepper`
runs exactly the bank's per-step work in C: ``mj_step1``; the valves
``p = p (1 - alpha) + alpha p_cmd``; ``x = clip(a0 + a1 L, x_lo, x_hi)``, ``y = p / dp``; the
bilinear cell ``c0 + c1 fx + c2 fy + c3 fx fy`` written to ``ctrl``; ``mj_step2``. It reads the
bank's own arrays (cells, pressures, commands), so commands set through the bank take effect and
the bank's readouts stay valid. ``tests/robot/test_arm_cstep.py`` checks it against
``MuscleBank.step``.

It needs a C compiler (``cc``) at first use: the ~40-line source is compiled once into the user
cache (``$XDG_CACHE_HOME/hpam`` or ``~/.cache/hpam``) and loaded with ctypes; it calls
``mj_step1``/``mj_step2`` of the ``libmujoco`` that the ``mujoco`` package ships. Without a
compiler :func:`compiled_stepper` returns None and the caller falls back to the numpy bank.
Only banks with the force column alone (no auxiliary outputs) are supported.
"""

from __future__ import annotations

import ctypes
import glob
import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import mujoco
import numpy as np

from .bank import MuscleBank

_SRC = r"""
typedef void (*stepfn)(const void*, void*);
void bank_run(long nstep, stepfn s1, stepfn s2, const void* m, void* d, long n,
              const double* L, double* ctrl, const long* ctrl_ids, double* p,
              const double* acmd, double keep, double a0, double a1, double x_lo, double x_hi,
              double inv_dp, const double* cells, long stride) {
    for (long s = 0; s < nstep; ++s) {
        s1(m, d);
        for (long i = 0; i < n; ++i) {
            double pi = p[i] * keep;
            pi = pi + acmd[i];
            p[i] = pi;
            double x = L[i] * a1;
            x = x + a0;
            if (x < x_lo) x = x_lo;
            if (x > x_hi) x = x_hi;
            double y = pi * inv_dp;
            long ix = (long)x, iy = (long)y;
            double fx = x - (double)ix, fy = y - (double)iy;
            const double* c = cells + 4 * (iy * stride + ix);
            double fxy = fx * fy;
            ctrl[ctrl_ids[i]] = ((c[0] + fx * c[1]) + fy * c[2]) + fxy * c[3];
        }
        s2(m, d);
    }
}
"""

_LIB = None
_LIB_TRIED = False


def _cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "hpam"


def _load_lib():
    global _LIB, _LIB_TRIED  # a process-wide cache of a loaded shared library, not model state
    if _LIB_TRIED:
        return _LIB
    _LIB_TRIED = True
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        return None
    tag = hashlib.sha256(_SRC.encode()).hexdigest()[:16]
    so = _cache_dir() / f"arm_cstep_{tag}.so"
    try:
        if not so.exists():
            so.parent.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryDirectory(prefix="arm_cstep_") as tmp:
                src = Path(tmp) / "bank.c"
                src.write_text(_SRC)
                out = Path(tmp) / "bank.so"
                subprocess.run([cc, "-O2", "-ffp-contract=off", "-fPIC", "-shared", str(src),
                                "-o", str(out)], check=True, capture_output=True, timeout=60)
                tmp_so = so.with_suffix(f".{os.getpid()}.tmp")
                shutil.copyfile(out, tmp_so)
                os.replace(tmp_so, so)
        lib = ctypes.CDLL(str(so))
    except (OSError, subprocess.SubprocessError):
        return None
    f = lib.bank_run
    f.restype = None
    P = ctypes.c_void_p
    D = ctypes.c_double
    f.argtypes = [ctypes.c_long, P, P, P, P, ctypes.c_long, P, P, P, P, P, D, D, D, D, D, D, P,
                  ctypes.c_long]
    libs = glob.glob(os.path.join(os.path.dirname(mujoco.__file__), "libmujoco.so*"))
    if not libs:
        return None
    mj = ctypes.CDLL(libs[0])
    _LIB = (f, ctypes.cast(mj.mj_step1, P).value, ctypes.cast(mj.mj_step2, P).value)
    return _LIB


class CompiledStepper:
    """``bank.step(n)`` in C for a force-only :class:`MuscleBank` (see the module docstring)."""

    def __init__(self, bank: MuscleBank, lib) -> None:
        if bank.output.shape[1] != 1:
            raise ValueError("CompiledStepper supports banks without auxiliary outputs only")
        self.bank = bank
        self._f, self._s1, self._s2 = lib
        c = bank.curves
        self._cells = np.ascontiguousarray(bank._cells[:, :, 0])  # (ncells, 4)
        self._ids = np.ascontiguousarray(bank.ctrl_ids[:, 0], dtype=np.int64)
        self._L = bank.tendon_ids.astype(np.int64)
        self._ten = bank.data.ten_length
        self._ctrl = bank.data.ctrl
        self._scalars = (1.0 - bank._alpha, bank._a0, bank._a1, c.x_lo, c.x_hi, c.inv_dp)
        contiguous = np.all(np.diff(bank.tendon_ids) == 1)
        if not contiguous:
            raise ValueError("CompiledStepper needs the bank's tendons to be contiguous")
        self._L_addr = self._ten.ctypes.data + 8 * int(bank.tendon_ids[0])

    def step(self, nstep: int = 1) -> None:
        b = self.bank
        # the bank's arrays are written in place (keep=1-alpha as the bank's own valve update)
        self._f(int(nstep), self._s1, self._s2, b.model._address, b.data._address, b.n,
                self._L_addr, self._ctrl.ctypes.data, self._ids.ctypes.data,
                b.pressure_kpa.ctypes.data, b._acmd.ctypes.data, *self._scalars,
                self._cells.ctypes.data, b.curves.stride)


def compiled_stepper(bank: MuscleBank) -> CompiledStepper | None:
    """A :class:`CompiledStepper` for ``bank``, or None when no compiler/library is available or
    the bank has auxiliary outputs."""
    if bank.output.shape[1] != 1 or not np.all(np.diff(bank.tendon_ids) == 1):
        return None
    lib = _load_lib()
    return None if lib is None else CompiledStepper(bank, lib)


__all__ = ["CompiledStepper", "compiled_stepper"]
