"""Host-side tests of the subject of tests/integration/test_parts.py."""

import numpy as np
import pytest

from taichi_chaff.validation.parts import (
    BRICK_TOL,
    LIN_C,
    brick_drag,
    lin_law_distance,
)

from helpers import run_cli


def test_law_distance_inverts_the_law():
    K, U = 1.3e4, 238.0
    for level in (0.5, 0.9):
        x = lin_law_distance(level, K, U)
        x_star = 9.80665 * x / U**2
        assert 1 - np.exp(-np.sqrt(2 * LIN_C * K * x_star)) == pytest.approx(level, rel=1e-12)
    assert lin_law_distance(0.9, K, U) == pytest.approx(1.28, abs=0.02)  # about 1.3 m for aluminium


def test_parts_flags(capsys, tmp_path):
    rc, _, err = run_cli(capsys, ["validate", "--parts", "--plates", "-o", str(tmp_path / "p")])
    assert rc == 2 and err == "taichi-chaff: error: argument --plates: not allowed with argument --parts\n"
    rc, _, err = run_cli(capsys, ["validate", "--parts", "--seeds", "3", "-o", str(tmp_path / "p")])
    assert rc == 2 and "not to --parts" in err
    assert not (tmp_path / "p").exists()


def test_crossflow_drag_of_a_cube_against_hoerners_edge_on_cube():
    """The packet's drag law, given only the face-on cube's 1.05, gives the cube edge-on
    (45 deg) within BRICK_TOL of Hoerner's 0.80; its drag falls monotonically between."""
    b = brick_drag()
    assert b["cd_at"]["0.0"] == pytest.approx(1.05, rel=1e-12)
    assert b["cd_at"]["45.0"] == pytest.approx(1.05 / np.sqrt(2), rel=1e-9)  # |u|^3 summed
    assert abs(b["cd_at"]["45.0"] / 0.80 - 1) <= BRICK_TOL
    assert np.all(np.diff(b["cd"]) <= 1e-12)
