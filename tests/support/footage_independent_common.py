"""What the footage_independent tests of the tiers share (tests/unit, tests/integration, tests/validation)."""

from __future__ import annotations

from footage_gen import Scene

SCENE = Scene()
