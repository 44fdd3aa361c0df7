"""Fields written and read by one kernel (tidem/engine/field_copy.py) hold exactly the values
their own from_numpy / to_numpy would: real and int32 scalars and vectors of one and two
dimensions, and the fields it leaves to their own copy (0-D, float32, matrices)."""
import numpy as np
import taichi as ti

from tidem.engine import field_copy


def test_fields_written_and_read_in_one_kernel_keep_every_bit():
    rng = np.random.default_rng(7)
    fields = {"scalar": ti.field(ti.f64, shape=5), "ints": ti.field(ti.i32, shape=(3, 4)),
              "vectors": ti.Vector.field(3, ti.f64, shape=6), "quaternions": ti.Vector.field(4, ti.f64, shape=(2, 3)),
              "int_vectors": ti.Vector.field(2, ti.i32, shape=4), "zero_d": ti.Vector.field(3, ti.f64, shape=()),
              "single": ti.field(ti.f32, shape=3), "matrices": ti.Matrix.field(2, 3, ti.f64, shape=2)}
    values = {name: (rng.integers(-2**31, 2**31 - 1, field_copy.value_shape(f), dtype=np.int64).astype(np.int32)
                     if f.dtype == ti.i32 else rng.standard_normal(field_copy.value_shape(f)) * 1e-300 ** rng.random())
              for name, f in fields.items()}
    values["single"] = values["single"].astype(np.float32)
    field_copy.write([(fields[name], value) for name, value in values.items()])
    kernels = {}
    for _ in range(2):  # compiled once, then reused
        read = field_copy.read(fields.values(), kernels)
        for (name, field), got in zip(fields.items(), read):
            np.testing.assert_array_equal(got, values[name], err_msg=name)
            np.testing.assert_array_equal(got, field.to_numpy(), err_msg=name)
            assert got.dtype == field.to_numpy().dtype, name
    assert len(kernels) == 1
