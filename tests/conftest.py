"""Fixtures and hooks of the test suite; the shared helpers are in ``support/``.

``--arch`` picks the Taichi arch of the tests marked ``gpu`` (default cpu, where they
run with the rest). With ``--arch cuda`` only those run: the others start Taichi on
the CPU, which would restart it between the GPU tests.
"""

from __future__ import annotations

import pytest

from taichi_chaff import runtime

# The fixtures that tests of more than one tier share (tests/support)
pytest_plugins = ["api_common", "cli_common", "compare_common", "grid_common",
                  "outputs_common", "predict_common"]


def pytest_addoption(parser):
    parser.addoption("--arch", choices=("cpu", "cuda"), default="cpu",
                     help="Taichi arch of the tests marked gpu (default: cpu)")


def pytest_collection_modifyitems(config, items):
    if config.getoption("--arch") == "cpu":
        return
    skip = pytest.mark.skip(reason="--arch cuda runs only the tests marked gpu")
    for item in items:
        if "gpu" not in item.keywords:
            item.add_marker(skip)


@pytest.fixture(scope="session")
def ti_runtime(request):
    """Taichi started on ``--arch`` in double precision (what ``runtime.init`` returns);
    the tests that use it are skipped where that arch is not available."""
    arch = request.config.getoption("--arch")
    try:
        return runtime.init(arch, "f64", None)
    except runtime.ArchError as err:  # Taichi would have fallen back to another arch
        pytest.skip(str(err))


@pytest.fixture(scope="session")
def ti_arch(request, ti_runtime) -> str:
    """The arch name given by ``--arch`` (cpu or cuda), once Taichi has started on it."""
    return request.config.getoption("--arch")
