"""The rows port_step_packed reads a body FMU's arrays from (gearcore.dynamics.kernel).

A body FMU's fast step passes port_step's 51 arrays as one array of (address, shape) rows;
an array the compiled views cannot stand for (another dtype or rank, not C-contiguous)
must make the packing refuse, so the slave keeps the plain call.  The packed call's
results are compared bit for bit with the Python path in tests/fmus/test_fmu_shared_values.py.
"""

import numpy as np

from gearcore.dynamics import kernel as K


def arrays():
    return [np.zeros((3, 4, 5)[:ndim], dtype=dtype) for dtype, ndim in K.PORT_ARRAYS]


def test_rows_hold_each_arrays_address_and_shape():
    a = arrays()
    rows = K.pack_port_arrays(a)
    assert rows.shape == (len(K.PORT_ARRAYS), 4) == (51, 4) and rows.dtype == np.int64
    for row, x in zip(rows, a):
        assert row[0] == x.ctypes.data
        assert tuple(row[1:1 + x.ndim]) == x.shape and not row[1 + x.ndim:].any()


def test_a_packed_view_writes_the_callers_array():
    a = arrays()
    rows = K.pack_port_arrays(a)
    a[0][:] = [1.0, 2.0, 3.0]
    # port_step_packed's first view is the values block: the shared memory itself
    assert K._f1(rows, 0).tolist() == [1.0, 2.0, 3.0]
    K._f3(rows, 50)[2, 3, 4] = 7.0   # the last: port_step's fz0
    assert a[50][2, 3, 4] == 7.0


def test_an_array_the_views_cannot_stand_for_is_refused():
    for r, bad in ((0, np.zeros(6)[::2]), (1, np.zeros((3, 4))), (2, np.zeros(3, dtype=np.int64)),
                   (50, np.zeros((5, 4, 3)).transpose())):
        a = arrays()
        a[r] = bad
        assert K.pack_port_arrays(a) is None, r
    assert K.pack_port_arrays(arrays()[:-1]) is None
