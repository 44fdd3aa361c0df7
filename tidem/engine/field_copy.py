"""Many Taichi fields copied into or out of numpy arrays by one kernel.

A field's own from_numpy / to_numpy compiles a kernel for that field (about 0.1 s each with
Taichi's fast compilation, benchmarks/README.md), and a simulation has some sixty fields: its set-up
and its first read-backs were mostly those compilations. Here one kernel copies a whole list
of fields of the real (float64) and int32 types, scalars or vectors, of any shape, through
two flat arrays in row-major order; a field of another type, of matrices or of one element
(0-D) keeps its own copy.
"""

import numpy as np
import taichi as ti

from tidem.engine.types import real

UNROLL = 32  # fields per static loop: Taichi warns beyond 32 unrolled iterations


def element(field) -> tuple[int, int]:
    """(rows, columns) of a field's element: (0, 1) for a scalar, (n, 1) for a vector."""
    return (field.n, field.m) if isinstance(field, ti.MatrixField) else (0, 1)


def value_shape(field) -> tuple:
    """The numpy shape of a field's values (field shape, then element shape)."""
    rows, cols = element(field)
    return tuple(field.shape) + ((rows,) if cols == 1 and rows else (rows, cols) if rows else ())


def _copyable(field) -> bool:
    return field.dtype in (real, ti.i32) and len(field.shape) > 0 and element(field)[1] == 1


def _plan(fields) -> tuple[tuple, int, int]:
    """Each copyable field's (field, in the ints?, first value, vector length: 0 for a
    scalar), and the two flat arrays' sizes."""
    plan, sizes = [], [0, 0]
    for field in fields:
        ints = field.dtype == ti.i32
        plan.append((field, ints, sizes[ints], element(field)[0]))
        sizes[ints] += int(np.prod(value_shape(field), dtype=np.int64))
    return tuple(plan), sizes[0], sizes[1]


def _kernel(plan: tuple, into_fields: bool):
    """A kernel copying the planned fields from (into_fields) or to its two flat arrays."""

    @ti.kernel
    def copy(reals: ti.types.ndarray(dtype=real, ndim=1), ints: ti.types.ndarray(dtype=ti.i32, ndim=1)):
        for block in ti.static(range(0, len(plan), UNROLL)):
            for j in ti.static(range(block, min(block + UNROLL, len(plan)))):
                field, from_ints, first, rows = ti.static(*plan[j])
                size = ti.static(max(rows, 1))
                for I in ti.grouped(ti.ndrange(*field.shape)):
                    k = 0
                    for d in ti.static(range(len(field.shape))):
                        k = k * field.shape[d] + I[d]
                    for c in ti.static(range(size)):
                        if ti.static(from_ints):
                            _copy(ints, first + k * size + c, field, I, rows, c, into_fields)
                        else:
                            _copy(reals, first + k * size + c, field, I, rows, c, into_fields)

    return copy


def write(pairs) -> None:
    """Give each field of (field, values) pairs its values (shaped as from_numpy takes them;
    a struct field: a dict of its members' values), all in one kernel."""
    flat = []
    for field, values in pairs:
        members = ([(field.get_member_field(key), value) for key, value in values.items()]
                   if isinstance(field, ti.StructField) else [(field, values)])
        for member, value in members:
            value = np.asarray(value.to_numpy() if hasattr(value, "to_numpy") else value)
            if value.shape != value_shape(member):
                raise ValueError(f"values of shape {value.shape} for a field of values {value_shape(member)}")
            if _copyable(member):
                flat.append((member, value))
            elif not member.shape:
                member[None] = value.item() if value.ndim == 0 else value.tolist()
            else:
                member.from_numpy(value)
    plan, real_size, int_size = _plan([field for field, _ in flat])
    reals, ints = np.empty(real_size), np.empty(int_size, np.int32)
    for (field, value), (_, from_ints, first, _) in zip(flat, plan):
        into = ints if from_ints else reals
        into[first:first + value.size] = value.reshape(-1)
    _kernel(plan, True)(reals, ints)


def read(fields, kernels: dict) -> list[np.ndarray]:
    """Each field's values (as to_numpy gives them), the copyable ones by one kernel, kept
    compiled in `kernels` (the caller's dict, keyed by the fields) for the next read."""
    fields = tuple(fields)
    copyable = tuple(field for field in fields if _copyable(field))
    plan, real_size, int_size = _plan(copyable)
    key = tuple(id(field) for field in copyable)
    if key not in kernels:
        kernels[key] = _kernel(plan, False)
    reals, ints = np.empty(real_size), np.empty(int_size, np.int32)
    kernels[key](reals, ints)
    values = {}
    for field, from_ints, first, _ in plan:
        shape = value_shape(field)
        values[id(field)] = (ints if from_ints else reals)[first:first + int(np.prod(shape, dtype=np.int64))].reshape(shape)
    return [values[id(field)] if id(field) in values else field.to_numpy() for field in fields]


@ti.func
def _copy(flat: ti.template(), at, field: ti.template(), I, rows: ti.template(), c: ti.template(),
          into_field: ti.template()):
    """Component c of field's element I (rows 0: a scalar) from flat[at] (into_field) or to it."""
    if ti.static(into_field and rows == 0):
        field[I] = flat[at]
    elif ti.static(into_field):
        field[I][c] = flat[at]
    elif ti.static(rows == 0):
        flat[at] = field[I]
    else:
        flat[at] = field[I][c]
