"""Host-side tests of the subject of tests/integration/test_api.py."""

from __future__ import annotations

import pydoc
import re

import numpy as np
import pytest
from api_common import BLOCKS

import taichi_chaff


def test_there_are_examples():
    assert len(BLOCKS) >= 3


def test_tables_and_figures_of_a_result(default_run):
    from matplotlib.figure import Figure

    res = taichi_chaff.open_run(default_run[1])
    df = res.to_pandas()
    assert list(df.index) == list(res.times) and df.index.name == "t"
    assert np.array_equal(df["x_len"].to_numpy(), res.extents["x_len"])
    ds = res.to_xarray()
    assert np.array_equal(ds["y_len"].values, res.extents["y_len"])
    assert ds["pos"].dims == ("snapshot_time", "chaff", "axis") and ds["pos"].shape == (11, 30, 3)
    assert np.array_equal(ds["intensity_w_sr_cam"].values, res.intensity["cam"]["intensity_w_sr"])
    t, state = res.snapshot(0.05)
    assert t == pytest.approx(0.05)
    cloud = res.plot_cloud(0.05)
    side = cloud.axes[0].collections[0].get_offsets()  # the airborne foils, x against y
    assert isinstance(cloud, Figure) and len(side) == np.count_nonzero(state.grounded == 0)
    extents = res.plot_extents()
    x_line = extents.axes[0].lines[0]
    assert np.array_equal(x_line.get_ydata(), res.extents["x_len"])
    intensity = res.plot_intensity()
    assert np.array_equal(intensity.axes[0].lines[0].get_ydata(), res.intensity["cam"]["intensity_w_sr"])


def test_help_lists_the_public_names_only():
    text = pydoc.render_doc(taichi_chaff, renderer=pydoc.plaintext)
    funcs = re.findall(r"^    (\w+)\(", text.split("FUNCTIONS")[1], re.M)
    assert set(funcs) == {"calibrate", "compare", "open_run", "predict", "render", "run", "sweep"}
    tree = text.split("CLASSES")[1].split("    class ")[0]
    classes = re.findall(r"^ +taichi_chaff\.[\w.]+\.(\w+)\b", tree, re.M)
    assert set(classes) == {"ConfigError", "Fit", "Prediction", "RunResult", "RunWarning", "UserError"}
    for name in ("run", "predict", "sweep", "calibrate", "compare", "render"):
        fn = getattr(taichi_chaff, name)
        assert fn.__doc__ and "kwargs" not in str(pydoc.inspect.signature(fn)), name


def test_render_stays_the_function_once_the_render_subpackage_is_imported():
    import taichi_chaff.render.renderer  # noqa: F401 - sets the package's attribute `render`
    from taichi_chaff.render.radiometry import inband_radiance  # noqa: F401 - still importable

    assert callable(taichi_chaff.render) and taichi_chaff.render.__name__ == "render"
