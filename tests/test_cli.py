"""The command line (tidem/cli.py) as users call it: python -m tidem ..."""
import json
import subprocess
import sys

import numpy as np

from geometry.cloud import random_cloud
from tidem.packing import write_packing


def tidem(*args):
    return subprocess.run([sys.executable, "-m", "tidem", *args], capture_output=True, text=True, timeout=600)


def test_help_lists_the_subcommands():
    out = tidem("--help")
    assert out.returncode == 0
    for command in ("bench",):
        assert command in out.stdout


def test_bench_prints_one_json_object_with_the_spec_keys(tmp_path):
    cloud = random_cloud((0, 0, 0), (0.1, 0.1, 0.1), (0.004, 0.008), 200, seed=4)
    write_packing(tmp_path / "p.txt", cloud)
    out = tidem("bench", "--packing", str(tmp_path / "p.txt"), "--steps", "30", "--arch", "cpu", "--json")
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert result["n_particles"] == len(cloud) and result["steps"] == 30
    assert result["particle_steps_per_s"] == np.float64(result["n_particles"] * 30 / result["seconds"])
    assert result["arch"] == "cpu" and result["contacts"] >= 0


def test_bench_rejects_a_missing_file_clearly(tmp_path):
    out = tidem("bench", "--packing", str(tmp_path / "nope.txt"), "--json")
    assert out.returncode == 2 and "nope.txt" in out.stderr
