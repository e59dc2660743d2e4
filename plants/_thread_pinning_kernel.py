"""The compiled side of :mod:`plants._thread_pinning` (imports numba; loaded on first use).

libc's ``sched_setaffinity`` and ``sched_getcpu`` are called by symbol name: each intrinsic
declares the C function in the kernel's LLVM module (as numba declares libm's), and the JIT
links it against the process's libc when the kernel is loaded. Nothing in the compiled code
is a Python object or a ctypes address, so numba's disk cache keeps the kernels and a new
process loads them in milliseconds instead of compiling them (~0.3 s with a ctypes call).
"""

from __future__ import annotations

import numba
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic


@intrinsic
def _sched_setaffinity(typingctx, nbytes, address):  # type: ignore[no-untyped-def]  # pragma: no cover
    """``sched_setaffinity(0, nbytes, (cpu_set_t *) address)`` for the calling thread.

    ``nbytes`` (intp) is the size of the mask, ``address`` (uintp) where it starts; returns
    libc's int32 result (0, or -1 with errno set).
    """
    sig = types.int32(types.intp, types.uintp)

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        int32 = ir.IntType(32)
        byte_ptr = ir.IntType(8).as_pointer()
        size_t = context.get_value_type(types.intp)
        fnty = ir.FunctionType(int32, [int32, size_t, byte_ptr])
        fn = cgutils.get_or_insert_function(builder.module, fnty, "sched_setaffinity")
        mask = builder.inttoptr(args[1], byte_ptr)
        return builder.call(fn, [ir.Constant(int32, 0), args[0], mask])

    return sig, codegen


@intrinsic
def _sched_getcpu(typingctx):  # type: ignore[no-untyped-def]  # pragma: no cover
    """libc's ``sched_getcpu()``: the CPU the calling thread runs on (int32; -1 on error)."""
    sig = types.int32()

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        fnty = ir.FunctionType(ir.IntType(32), [])
        fn = cgutils.get_or_insert_function(builder.module, fnty, "sched_getcpu")
        return builder.call(fn, [])

    return sig, codegen


@numba.njit(parallel=True, cache=True)
def pin(masks, result):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """Worker ``t`` restricts itself to the CPUs of ``masks[t]``; its result in ``result[t]``.

    ``masks``: (threads, words) uint64 ``cpu_set_t`` bit masks, C-contiguous rows;
    ``result``: (threads,) int64, libc's result per worker (0 on success). One ``prange``
    iteration per thread: numba's workqueue gives each worker one chunk.
    """
    nbytes = masks.shape[1] * 8
    for _ in numba.prange(masks.shape[0]):
        t = numba.get_thread_id()
        result[t] = _sched_setaffinity(nbytes, masks[t].ctypes.data)


@numba.njit(parallel=True, cache=True)
def worker_cpus(out):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """For each ``prange`` iteration ``i``: ``out[i] = (thread id, CPU it ran on)``.

    ``out``: (iterations, 2) int64. A check that the workers run where they were pinned.
    """
    for i in numba.prange(out.shape[0]):
        out[i, 0] = numba.get_thread_id()
        out[i, 1] = _sched_getcpu()
