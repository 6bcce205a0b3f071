"""A software prefetch for Numba kernels: ``prefetch(array, index)`` asks the CPU to bring the
cache line where ``array[index]`` begins in ahead of its use, without waiting for it.

Memory-bound kernels whose next addresses are known early (the best-first search's next node,
the rows of an open-list band) use it to overlap the cache misses with other work. It compiles
to LLVM's ``llvm.prefetch`` (read, high locality); an index out of range is harmless (no fault:
a prefetch never traps), but callers keep to valid ones anyway.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, cast

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic


@intrinsic
def _prefetch(typingctx: Any, arr: Any, idx: Any) -> Any:
    """``prefetch(arr, i)`` inside ``@njit`` code: start loading the line where ``arr[i]``
    begins (``arr`` an array of any dimension, ``i`` an index along its first axis)."""
    if not isinstance(arr, types.Array) or not isinstance(idx, types.Integer):
        return None
    sig = types.void(arr, idx)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        aryty = signature.args[0]
        ary = context.make_array(aryty)(context, builder, args[0])
        stride = cgutils.unpack_tuple(builder, ary.strides, aryty.ndim)[0]
        i = context.cast(builder, args[1], signature.args[1], types.intp)
        i8p = ir.IntType(8).as_pointer()
        base = builder.bitcast(ary.data, i8p)
        ptr = builder.gep(base, [builder.mul(i, stride)])
        i32 = ir.IntType(32)
        fnty = ir.FunctionType(ir.VoidType(), [i8p, i32, i32, i32])
        fn = cgutils.get_or_insert_function(builder.module, fnty, "llvm.prefetch.p0")
        builder.call(fn, [ptr, i32(0), i32(3), i32(1)])
        return context.get_dummy_value()

    return sig, codegen


#: ``prefetch(arr, i)`` (typed for callers: the intrinsic takes its typing context itself).
prefetch = cast("Callable[[Any, int], None]", _prefetch)
