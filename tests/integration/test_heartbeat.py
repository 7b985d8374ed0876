"""What a long command says while it works: the compile notice, and the plain progress
lines without a terminal (taichi_chaff.heartbeat, runtime.FirstLaunch)."""

from __future__ import annotations

import os
import re
import subprocess
import sys

from taichi_chaff.runtime import MARKER, NOTICE

# A step that holds Python's lock for its whole length, as a kernel launch does
SLOW_STEP = """
import sys, time
from taichi_chaff.heartbeat import Heartbeat
with Heartbeat("work", every=0.25) as beat:
    beat.status("step 1 of 2")
    t0 = time.monotonic()
    while time.monotonic() - t0 < 1.6:
        sum(range(2_000_000))  # one C call: no other thread of this process runs meanwhile
    beat.status("step 2 of 2")
    sum(range(1000))
print("done", file=sys.stderr)
"""


def test_heartbeat_writes_lines_while_the_process_is_busy():
    err = subprocess.run([sys.executable, "-c", SLOW_STEP], capture_output=True, text=True,
                         timeout=60, check=True).stderr.splitlines()
    beats = [line for line in err if line.startswith("work: ")]
    # 1.6 s at one line per 0.25 s: at least 4, never more than one per period
    assert 4 <= len(beats) <= 1.6 / 0.25 + 1, err
    assert all(re.fullmatch(r"work: step 1 of 2 \(0:00:0\d elapsed\)", b) for b in beats), beats
    assert err[-1] == "done"  # the process has ended with the run: no line after it


TINY = ["--set", "chaff.count=8", "--set", "aero.enabled=false", "--set", "time.duration_s=0.05",
        "--set", "cameras=[]"]


def _run(tmp_path, name, *extra, cache, sets=()):
    env = {**os.environ, "TI_OFFLINE_CACHE_FILE_PATH": str(cache), "TAICHI_CHAFF_HEARTBEAT_S": "0.3"}
    return subprocess.run([sys.executable, "-m", "taichi_chaff", *extra, "run", "-o", str(tmp_path / name),
                           *TINY, *sets], capture_output=True, text=True, timeout=300, env=env)


def test_compile_notice_only_when_kernels_compile(tmp_path):
    """The notice comes first on stderr when the kernels compile (an empty cache), never
    with -q, and not once the marker beside Taichi's cache records them, whatever the
    physics terms (read at run time: the same kernels)."""
    cache = tmp_path / "cache"
    notice = NOTICE.split("(")[0]
    quiet = _run(tmp_path, "q", "-q", cache=tmp_path / "quiet")
    assert quiet.returncode == 0 and quiet.stderr == "", quiet.stderr  # no notice, no lines
    assert (tmp_path / "quiet" / MARKER).is_file()
    first = _run(tmp_path, "a", cache=cache)
    assert first.returncode == 0, first.stderr
    lines = first.stderr.splitlines()
    assert lines[0].startswith(notice), first.stderr  # before anything else
    # while it compiles (seconds, with Python's lock held): the plain lines, none of the bar's
    beats = [line for line in lines[1:] if line.startswith("simulating: t = 0.000 of 0.05 s (0.0%)")]
    assert len(beats) >= 2 and len(beats) == len(lines) - 1, first.stderr
    again = _run(tmp_path, "b", cache=cache)
    assert again.returncode == 0 and notice not in again.stderr, again.stderr
    other = _run(tmp_path, "c", cache=cache, sets=["--set", "aero.enabled=true", "--set",
                                                   "interference.enabled=false", "--set",
                                                   "aero.preset=physical", "--set", "ground.enabled=false"])
    assert other.returncode == 0 and notice not in other.stderr, other.stderr


def test_warmup_compiles_what_the_default_run_needs(tmp_path):
    """``taichi-chaff warmup`` ends with exit 0 and its seconds on stdout; then a default run
    with its cameras, at another count and with another preset, compiles nothing on that
    cache: no notice, the renderer's kernels included (it compiles from an empty cache)."""
    env = {**os.environ, "TI_OFFLINE_CACHE_FILE_PATH": str(tmp_path / "cache")}
    warm = subprocess.run([sys.executable, "-m", "taichi_chaff", "warmup"], capture_output=True,
                          text=True, timeout=1200, env=env)
    assert warm.returncode == 0, warm.stderr
    assert re.search(r"kernel cache \(\d+\.\d s\)$", warm.stdout.strip()), warm.stdout
    run = subprocess.run([sys.executable, "-m", "taichi_chaff", "run", "-o", str(tmp_path / "run"),
                          "--no-progress", "--set", "chaff.count=40", "--set", "time.duration_s=0.02",
                          "--set", "time.output_interval_s=0.01", "--set", "aero.preset=physical"],
                         capture_output=True, text=True, timeout=600, env=env)
    assert run.returncode == 0, run.stderr
    assert NOTICE.split("(")[0] not in run.stderr, run.stderr
    assert list((tmp_path / "run" / "frames").iterdir())  # the cameras rendered
