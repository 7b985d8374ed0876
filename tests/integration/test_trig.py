"""The inline inverse cosine of the interference pass (``taichi_chaff.kernels.trig``)
against NumPy's, which calls the C library."""

import numpy as np
import pytest
import taichi as ti

from taichi_chaff.kernels.trig import acos_unit

pytestmark = pytest.mark.gpu  # on the --arch of the run


def test_acos_unit_within_two_ulp_of_numpy(ti_runtime):
    # Dense on [0, 1], with both ends, the branch point 1/2 and its neighbours, and
    # arguments next to 1, where acos has its infinite slope.
    x = np.concatenate([np.linspace(0.0, 1.0, 200_001), [0.5, np.nextafter(0.5, 0), np.nextafter(0.5, 1)],
                        1.0 - np.geomspace(1e-16, 1e-3, 1000)])
    xs = ti.field(ti.f64, shape=len(x))
    out = ti.field(ti.f64, shape=len(x))
    xs.from_numpy(x)

    @ti.kernel
    def fill():
        for i in xs:
            out[i] = acos_unit(xs[i])

    fill()
    ref = np.arccos(x)
    ulp = np.spacing(np.maximum(ref, 1e-200))  # (no subnormals: the runtime flushes them)
    err = np.abs(out.to_numpy() - ref) / ulp
    assert err.max() <= 2.0
    assert np.mean(err > 1.0) < 1e-3
