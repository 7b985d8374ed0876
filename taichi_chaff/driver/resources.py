"""Up-front check that a run fits: the bytes of its device fields, host copies and
snapshots against the free memory, and its snapshots against the free disk."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

from taichi_chaff.errors import ConfigError
from taichi_chaff.scenario.schema import Scenario

I32 = 4
F64 = 8
MEMORY_SHARE = 0.8  # of the available memory a run may take
DISK_SHARE = 0.9  # of the free disk its snapshots may take
MEMINFO = Path("/proc/meminfo")  # where psutil is missing (Linux)


def float_bytes(precision: str) -> int:
    return 8 if precision == "f64" else 4


def field_capacity(n: int) -> int:
    """The chaffs the device fields of n chaffs hold (a capacity class)."""
    from taichi_chaff.physics.solver import capacity

    return capacity(n)


def chaff_field_bytes(precision: str, packets: bool = False) -> int:
    """Device bytes per chaff of the fields' capacity (``field_capacity``)."""
    # ChaffFields: pos, vel, omega, normal, air (3), quat (4), ax, ay, h (1) floats;
    # grounded, accepted, rejected (i32); with packets, shed (1 float) and count, size,
    # owner, rank, faces (i32)
    return 22 * float_bytes(precision) + 3 * I32 + (float_bytes(precision) + 5 * I32) * packets


def table_bytes(sc: Scenario) -> int:
    """Device bytes of the coefficient and damping tables (independent of the count)."""
    from taichi_chaff.physics.aero import scenario_table
    from taichi_chaff.physics.solver import damping_rates

    # ChaffFields.coef: 3 floats per node of the device table; .damp, .stream_damp: 2 per
    # node of the rate tables
    nodes = math.prod(scenario_table(sc.aero).device_table().values.shape[:3])
    rows = sum(math.prod(t.shape[:2]) for t in damping_rates(sc))
    return (3 * nodes + 2 * rows) * float_bytes(sc.numerics.precision)


def grid_bytes(sc: Scenario) -> int:
    """Device bytes of the neighbour grid and the interference stage; zero when there is none."""
    from taichi_chaff.physics.interference import table_size
    from taichi_chaff.physics.terms import Terms

    if not Terms.of(sc).interference:  # as Simulation builds it
        return 0
    n = field_capacity(sc.chaff.count)
    buckets = max(table_size(sc.interference, sc.chaff.count), 2 * n)
    # HashGrid: cell (3 i32), bucket, entries (i32), sorted_pos (3 floats) per chaff;
    # count, start (i32) per bucket, plus start's end. InterferenceStage: sorted_normal
    # (3 floats), sorted_grounded, lead (i32) per chaff
    return n * (7 * I32 + 6 * float_bytes(sc.numerics.precision)) + (2 * buckets + 1) * I32


def host_bytes(precision: str) -> int:
    """Host bytes per chaff at an output time."""
    # Simulation.state(): pos, vel, omega (3), quat (4) floats, grounded (i32); its
    # triad (9 f64) and the f64 quaternion scipy makes it from; the percentile copy of pos
    return 16 * float_bytes(precision) + I32 + 13 * F64


def start_bytes() -> int:
    """Host bytes per chaff of the launched cloud, held for the whole run."""
    # physics.launcher.initial_cloud: pos, vel, omega (3), quat (4) f64, grounded
    return 13 * F64 + I32


def memory_snapshot_bytes(precision: str) -> int:
    """Bytes per chaff of one snapshot kept in memory."""
    # CloudState from Simulation.state(): pos, vel, omega (3), quat (4) floats, grounded (i32)
    return 13 * float_bytes(precision) + I32


def disk_snapshot_bytes() -> int:
    """Bytes per chaff of one snapshot in snapshots.h5."""
    from taichi_chaff.driver.rundir import SNAPSHOT_FIELDS

    # the SnapshotFile output's datasets: grounded as i1, the others (pos, vel, triad, omega) as f8
    return sum(1 if name == "grounded" else F64 * math.prod(shape)
               for name, shape in SNAPSHOT_FIELDS.items())


def run_memory_bytes(sc: Scenario, keep_in_memory: bool, n_snapshots: int) -> int:
    """Memory a run needs: device fields and tables, host copies, kept snapshots."""
    n, p = sc.chaff.count, sc.numerics.precision
    kept = n * memory_snapshot_bytes(p) * n_snapshots if keep_in_memory else 0
    packets = sc.packets.enabled and sc.aero.enabled
    return (field_capacity(n) * chaff_field_bytes(p, packets) + n * (host_bytes(p) + start_bytes())
            + table_bytes(sc)
            + grid_bytes(sc) + kept)


def meminfo_available(text: str) -> int | None:
    """MemAvailable of a /proc/meminfo text, in bytes (None when absent)."""
    for line in text.splitlines():
        key, _, value = line.partition(":")
        if key.strip() == "MemAvailable":
            return int(value.split()[0]) * 1024  # the kernel writes kB (KiB)
    return None


def available_memory() -> int | None:
    """Memory available to a new process, in bytes; None where it cannot be read."""
    try:
        import psutil

        return int(psutil.virtual_memory().available)
    except (ImportError, NotImplementedError, OSError):  # no psutil, or no support here
        pass
    try:
        return meminfo_available(MEMINFO.read_text())
    except (OSError, ValueError, IndexError):
        return None


def _free_disk(path: Path) -> int:
    root = path
    while not root.exists():
        root = root.parent
    return shutil.disk_usage(root).free


def check_resources(sc: Scenario, out_dir: Path | None, keep_in_memory: bool,
                    n_snapshots: int) -> None:
    """Refuse up front a run that cannot fit in memory or on disk (``ConfigError``).

    ``keep_in_memory``: the snapshots stay in the result; ``n_snapshots``: their
    number (the visited times), in memory or in ``out_dir``.
    """
    n = sc.chaff.count
    need = run_memory_bytes(sc, keep_in_memory, n_snapshots)
    avail = available_memory()
    if avail is not None and need > MEMORY_SHARE * avail:
        raise ConfigError(f"chaff.count: {n} chaffs need about {need / 2**30:.1f} GiB of memory, "
                          f"{avail / 2**30:.1f} GiB available")
    disk = n * disk_snapshot_bytes() * n_snapshots if sc.output.snapshots else 0
    if out_dir is not None and disk:
        free = _free_disk(Path(out_dir))
        if disk > DISK_SHARE * free:
            raise ConfigError(f"output.snapshots: about {disk / 2**30:.1f} GiB of snapshots, "
                              f"{free / 2**30:.1f} GiB free on disk (set output.snapshots=false)")
