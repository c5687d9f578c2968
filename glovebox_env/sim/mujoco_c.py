"""MuJoCo's C functions for compiled code: ``mj_step``, ``mj_jacSite`` and ``mj_solveM`` by address.

The compiled haptic loop (:mod:`glovebox_env.haptics.haptic_kernel`) steps MuJoCo without
returning to the interpreter: it calls these with the addresses of the Python bindings'
``MjModel`` and ``MjData`` (their ``_address``) and of numpy arrays (``array.ctypes.data``).
Under ``NUMBA_DISABLE_JIT=1`` they are the same C functions through ctypes.
"""

from __future__ import annotations

import ctypes
import glob
import os

import llvmlite.binding as llvm
import mujoco
import numba
from numba import types


def _mujoco_library_path() -> str:
    folder = os.path.dirname(mujoco.__file__)
    candidates = sorted(glob.glob(os.path.join(folder, "libmujoco*")) + glob.glob(os.path.join(folder, "mujoco.dll")))
    if not candidates:
        raise ImportError(f"no MuJoCo shared library next to the mujoco package in {folder}")
    return candidates[0]


# MuJoCo's C functions, pointers passed as integers (the bindings' _address, arrays' data).
_POINTER, _INT = types.intp, types.int32
if numba.config.DISABLE_JIT:
    # NUMBA_DISABLE_JIT=1 runs the loop as plain Python (to debug it): the same C functions
    # through ctypes.
    _library = ctypes.CDLL(_mujoco_library_path())
    mj_step = _library.mj_step
    mj_step.argtypes = [ctypes.c_void_p] * 2
    mj_jac_site = _library.mj_jacSite
    mj_jac_site.argtypes = [ctypes.c_void_p] * 4 + [ctypes.c_int]
    mj_solve_m = _library.mj_solveM
    mj_solve_m.argtypes = [ctypes.c_void_p] * 4 + [ctypes.c_int]
    for _function in (mj_step, mj_jac_site, mj_solve_m):
        _function.restype = None
else:
    # The bindings' extension modules have loaded this library already; this makes its
    # symbols visible to the compiled code, which calls the functions by name.
    llvm.load_library_permanently(_mujoco_library_path())
    mj_step = types.ExternalFunction("mj_step", types.void(_POINTER, _POINTER))
    mj_jac_site = types.ExternalFunction("mj_jacSite", types.void(_POINTER, _POINTER, _POINTER, _POINTER, _INT))
    mj_solve_m = types.ExternalFunction("mj_solveM", types.void(_POINTER, _POINTER, _POINTER, _POINTER, _INT))
