"""Atomic operations on int64 array elements for numba kernels that share memory across threads.

numba has no atomics of its own; these intrinsics emit LLVM's ``load atomic`` (acquire),
``store atomic`` (release) and ``cmpxchg`` (acquire-release) on ``a[i]`` of a C-contiguous 1-D
int64 array.  They are what two ``nogil`` kernels running on different threads need to hand work
to each other (:mod:`ppc_flight.core.taskboard`): a plain load in a spin loop may be
hoisted out of the loop by the compiler, and plain stores may become visible to the other core in
any order.  No bounds are checked.
"""

from __future__ import annotations

from numba import types
from numba.core import cgutils
from numba.extending import intrinsic


def _element_pointer(context, builder, array_type, array, index):
    ary = context.make_array(array_type)(context, builder, array)
    return cgutils.get_item_pointer(context, builder, array_type, ary, [index])


def _check(array, index):
    if not (isinstance(array, types.Array) and array.dtype == types.int64 and array.ndim == 1
            and isinstance(index, types.Integer)):
        raise TypeError("atomics take a 1-D int64 array and an integer index")


@intrinsic
def atomic_load(typingctx, array, index):
    """``a[i]`` read with acquire ordering."""
    _check(array, index)

    def codegen(context, builder, signature, args):
        ptr = _element_pointer(context, builder, signature.args[0], args[0], args[1])
        return builder.load_atomic(ptr, "acquire", 8)

    return types.int64(array, index), codegen


@intrinsic
def atomic_store(typingctx, array, index, value):
    """``a[i] = value`` written with release ordering."""
    _check(array, index)

    def codegen(context, builder, signature, args):
        ptr = _element_pointer(context, builder, signature.args[0], args[0], args[1])
        val = context.cast(builder, args[2], signature.args[2], types.int64)
        builder.store_atomic(val, ptr, "release", 8)
        return context.get_dummy_value()

    return types.none(array, index, value), codegen


@intrinsic
def atomic_cas(typingctx, array, index, expected, new):
    """``a[i] = new`` if ``a[i] == expected``, atomically (acquire-release); True if it swapped."""
    _check(array, index)

    def codegen(context, builder, signature, args):
        ptr = _element_pointer(context, builder, signature.args[0], args[0], args[1])
        exp = context.cast(builder, args[2], signature.args[2], types.int64)
        val = context.cast(builder, args[3], signature.args[3], types.int64)
        pair = builder.cmpxchg(ptr, exp, val, "acq_rel", "acquire")
        return builder.extract_value(pair, 1)

    return types.boolean(array, index, expected, new), codegen
