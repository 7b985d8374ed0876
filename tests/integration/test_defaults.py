"""One source of defaults: a dict scenario and ``--set`` both overlay the embedded sled
scenario, and ``run --print-config`` prints the resolved scenario with every default."""

import yaml
from defaults_common import SHORT, SHORT_SET

import taichi_chaff
from taichi_chaff.cli import main


def test_python_dict_and_cli_set_write_the_same_config(tmp_path):
    taichi_chaff.run(SHORT, out_dir=tmp_path / "py", plots=False)
    sets = [arg for item in SHORT_SET for arg in ("--set", item)]
    assert main(["run", *sets, "-o", str(tmp_path / "cli"), "--no-progress"]) == 0
    py, cli = ((tmp_path / d / "config.yaml").read_text() for d in ("py", "cli"))
    assert py == cli
    assert yaml.safe_load(py)["name"] == "sled_0p7ma"
