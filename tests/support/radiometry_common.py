"""What the radiometry tests of the tiers share (tests/unit, tests/integration, tests/validation)."""

from __future__ import annotations

MW = (3.7, 4.8)
