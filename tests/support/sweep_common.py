"""What the sweep tests of the tiers share (tests/unit, tests/integration, tests/validation)."""

from taichi_chaff import cli

# Over the sled scenario: a steel-like foil, the physical arm and no imagers.
TINY = {"chaff": {"count": 20, "density_kg_m3": 7800.0}, "launcher": {"stack_spacing_m": 1e-4},
        "interference": {"enabled": False}, "aero": {"cp_arm": "physical"}, "cameras": [],
        "time": {"duration_s": 0.01, "output_interval_s": 0.005}}


# The same as `sweep --set` options.
TINY_SET = ["chaff.count=20", "chaff.density_kg_m3=7800.0", "launcher.stack_spacing_m=1e-4",
            "interference.enabled=false", "aero.cp_arm=physical", "cameras=[]",
            "time.duration_s=0.01", "time.output_interval_s=0.005"]


VARY = ["aero.damping_scale=1,4"]


def cli_sweep(capsys, out, *args):
    """``taichi-chaff sweep`` of TINY (by --set) into ``out``: exit code, stderr lines."""
    sets = [a for o in TINY_SET for a in ("--set", o)]
    rc = cli.main(["sweep", *sets, "-o", str(out), "--no-progress", *args])
    return rc, capsys.readouterr().err.splitlines()
