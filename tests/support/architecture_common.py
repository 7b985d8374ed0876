"""What the architecture tests of the tiers share (tests/unit, tests/integration, tests/validation)."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _modules() -> dict[str, Path]:
    mods = {"taichi_chaff.kernels." + p.stem: p for p in (ROOT / "kernels").glob("*.py")}
    for p in (ROOT / "taichi_chaff").rglob("*.py"):
        parts = p.relative_to(ROOT).with_suffix("").parts
        mods[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = p
    return mods
