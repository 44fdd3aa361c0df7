"""The command line (tidem/cli.py) as users call it: python -m tidem ..."""
import json
import subprocess
import sys

import imageio.v3 as iio
import meshio
import numpy as np
import pandas as pd
import pytest

from geometry.cloud import random_cloud
from tidem.io.packing import write_packing


def tidem(*args):
    return subprocess.run([sys.executable, "-m", "tidem", *args], capture_output=True, text=True, timeout=600)


def test_help_lists_the_subcommands():
    out = tidem("--help")
    assert out.returncode == 0
    for command in ("run", "analyze", "render", "gallery", "sweep", "calibrate", "crosscheck", "sample", "gap",
                    "bench"):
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


def tiny_case_toml(name: str = "tiny", **test) -> str:
    """A case file of a tiny soil sample (some 180 spheres in a 0.1 m box, no cohesion or rolling)
    with the given [test] keys."""
    lines = [f'name = "{name}"', "[box]", "length = 0.1", "width = 0.1", "height = 0.1", "[soil]",
             "radius_min = 0.007", "radius_max = 0.011", "cohesion_kpa = 0.0", "rolling = false", "[test]"]
    return "\n".join(lines + [f"{key} = {value!r}" for key, value in test.items()]) + "\n"


TINY_CASE = tiny_case_toml(normal_stresses_kpa=[20.0], shear_strain_end=0.04, inertial_number=2e-3)


def test_run_writes_the_interface_files(tmp_path):
    (tmp_path / "tiny.toml").write_text(TINY_CASE)
    out = tidem("run", str(tmp_path / "tiny.toml"), "--out", str(tmp_path / "run"), "--arch", "cpu", "--quiet")
    assert out.returncode == 0, out.stderr
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    test = summary["tests"][0]
    for key in ("sigma_n", "peak_shear_stress", "strain_at_peak", "residual_shear_stress", "max_dilation"):
        assert key in test
    assert test["sigma_n"] == 20e3
    frame = pd.read_csv(tmp_path / "run" / "sigma_20" / "shear.csv")
    assert frame["shear_strain"].iloc[-1] >= 0.04
    assert frame["shear_stress"].max() == test["peak_shear_stress"]
    # the analyses ran on the snapshots (start, 2.5 %, end) and are in the summary
    analysis = tmp_path / "run" / "sigma_20" / "analysis"
    for name in ("rotation_profile", "rotation_section", "volumetric_strain_profile", "bands", "fabric", "rose",
                 "shear_surface"):
        assert len(pd.read_csv(analysis / f"{name}.csv")) > 0, name
    assert pd.read_csv(analysis / "fabric.csv")["shear_strain"].tolist() == pytest.approx([0, 0.025, 0.04], abs=1e-3)
    assert test["analysis"]["snapshots"] == 3 and test["analysis"]["dilation_zone_width"] > 0
    assert (tmp_path / "run" / "plots" / "shear_curves.png").stat().st_size > 10000
    # renders: a cross-section animation with a frame per snapshot, VTK files ParaView reads, the report
    renders = tmp_path / "run" / "renders"
    assert len(iio.imread(renders / "20kPa_section_rotation.gif", index=None)) == 3
    assert (renders / "20kPa_section_rotation.mp4").stat().st_size > 1000
    particles = meshio.read(tmp_path / "run" / "sigma_20" / "vtk" / "particles_strain_0.0400.vtu")
    assert len(particles.points) == json.loads((tmp_path / "run" / "sample.json").read_text())["spheres"]
    assert {"radius", "rotation", "displacement", "volumetric_strain"} <= set(particles.point_data)
    report = (tmp_path / "run" / "report.html").read_text()
    for text in ("<h2>Results</h2>", "<h2>Localization</h2>", "<h2>Warnings</h2>", "data:image/gif;base64,",
                 "shear curves"):
        assert text in report, text
    again = tidem("analyze", str(tmp_path / "run"))
    assert again.returncode == 0, again.stderr
    assert "dilation zone" in again.stdout
    assert json.loads((tmp_path / "run" / "summary.json").read_text())["tests"][0]["analysis"] == test["analysis"]
    # --resume keeps what is finished; `sample` reuses the cached sample of the run
    args = (str(tmp_path / "tiny.toml"), "--arch", "cpu")
    again = tidem("run", *args, "--out", str(tmp_path / "run"), "--resume")
    assert again.returncode == 0, again.stderr
    assert "finished before, kept" in again.stderr
    assert json.loads((tmp_path / "run" / "summary.json").read_text())["tests"] == summary["tests"]
    sample = tidem("sample", *args, "--out", str(tmp_path / "sample"), "--quiet")
    assert sample.returncode == 0, sample.stderr
    assert sample.stdout.startswith("reused cached sample")
    assert (tmp_path / "sample" / "sample.txt").read_text() == (tmp_path / "run" / "sample.txt").read_text()


def test_run_rejects_a_bad_case_before_computing(tmp_path):
    (tmp_path / "bad.toml").write_text(TINY_CASE.replace("radius_max = 0.011", "radius_max = 0.005"))
    out = tidem("run", str(tmp_path / "bad.toml"), "--out", str(tmp_path / "run"))
    assert out.returncode == 2
    assert "[soil] radius_max = 0.005 must be >= radius_min = 0.007" in out.stderr
    assert not (tmp_path / "run").exists()


def test_run_rejects_bad_seeds_and_observed_files_before_computing(tmp_path):
    (tmp_path / "tiny.toml").write_text(TINY_CASE)
    out = tidem("run", str(tmp_path / "tiny.toml"), "--out", str(tmp_path / "run"), "--seeds", "0")
    assert out.returncode == 2 and "--seeds 0: must be in [2, 1000]" in out.stderr
    (tmp_path / "obs.toml").write_text("box_length = 0.3\nbox_width = 0.3\ncurve = []\n")
    out = tidem("run", str(tmp_path / "tiny.toml"), "--out", str(tmp_path / "run"), "--observed",
                str(tmp_path / "obs.toml"))
    assert out.returncode == 2 and "the observed box is 0.3 x 0.3 m" in out.stderr
    out = tidem("run", str(tmp_path / "tiny.toml"), "--out", str(tmp_path / "run"), "--seeds", "2", "--ensemble")
    assert out.returncode == 2 and "--ensemble runs one packing's normal stresses together" in out.stderr
    assert not (tmp_path / "run").exists()


def test_resume_without_a_run_says_so(tmp_path):
    (tmp_path / "tiny.toml").write_text(TINY_CASE)
    out = tidem("run", str(tmp_path / "tiny.toml"), "--out", str(tmp_path / "empty"), "--resume")
    assert out.returncode == 2 and "holds no run to resume" in out.stderr


def test_crosscheck_without_yade_says_how_to_install_it():
    out = tidem("crosscheck", "yade", "--yade", "no-such-yade-binary")
    assert out.returncode == 2 and "apt-get install yade" in out.stderr


def test_sweep_and_calibrate_reject_bad_settings_before_running(tmp_path):
    out = tidem("sweep", "--set", "soil.friction_deg=10,95", "--out", str(tmp_path / "sweep"))
    assert out.returncode == 2 and "[soil] friction_deg = 95 is outside the allowed range" in out.stderr
    assert not (tmp_path / "sweep").exists()
    (tmp_path / "obs.toml").write_text("box_length = 0.2\n")
    out = tidem("calibrate", "--observed", str(tmp_path / "obs.toml"), "--params", "soil.friction_deg=30:10",
                "--out", str(tmp_path / "fit"))
    assert out.returncode == 2 and "lo < hi" in out.stderr


def test_gap_rejects_bad_settings_before_running(tmp_path):
    out = tidem("gap", "twin", "--effect", "cohesion", "--strength", "500", "--out", str(tmp_path / "twin"))
    assert out.returncode == 2 and "--strength 500.0: cohesion takes 5 to 60 kPa" in out.stderr
    assert not (tmp_path / "twin").exists()
    strain = np.linspace(0, 0.25, 11)
    for sigma in (13.9, 25.2):
        pd.DataFrame({"shear_strain": strain, "shear_stress": 1e3 * sigma * np.tanh(strain / 0.02)}).to_csv(
            tmp_path / f"o{sigma}.csv", index=False)
    (tmp_path / "obs.toml").write_text('box_length = 0.2\nbox_width = 0.2\n[[curve]]\nsigma_kpa = 13.9\n'
                                       'file = "o13.9.csv"\n[[curve]]\nsigma_kpa = 25.2\nfile = "o25.2.csv"\n')
    out = tidem("gap", "diagnose", "--observed", str(tmp_path / "obs.toml"), "--effects", "breakage",
                "--out", str(tmp_path / "d"))
    assert out.returncode == 2 and "--effects ['breakage']: not a registered effect" in out.stderr
    assert "rolling_resistance" in out.stderr and not (tmp_path / "d").exists()
    out = tidem("gap", "diagnose", "--observed", str(tmp_path / "obs.toml"), "--holdout-sigma", "32",
                "--out", str(tmp_path / "d"))
    assert out.returncode == 2 and "--holdout-sigma [32.0]: no observed curve there" in out.stderr


def test_a_run_without_snapshots_writes_its_report_with_the_observed_curves_and_says_what_it_skipped(tmp_path):
    """What `run` prints as made exists: with [test] snapshot_every_strain = 0 and --observed, the
    report is written (results, observed comparison), the skipped analyses and renders are named
    with their reason, and the printed report path is that file."""
    case = tmp_path / "case.toml"
    case.write_text(tiny_case_toml("tiny-nosnap", normal_stresses_kpa=[20.0], shear_strain_end=0.02,
                                   inertial_number=2e-3, snapshot_every_strain=0.0))
    strain = np.linspace(0, 0.02, 9)
    pd.DataFrame({"shear_strain": strain, "shear_stress": 14e3 * np.tanh(strain / 0.004)}).to_csv(
        tmp_path / "obs.csv", index=False)
    (tmp_path / "obs.toml").write_text('box_length = 0.1\nbox_width = 0.1\n[[curve]]\nsigma_kpa = 20\nfile = "obs.csv"\n')
    out = tidem("run", str(case), "--out", str(tmp_path / "run"), "--observed", str(tmp_path / "obs.toml"), "--quiet")
    assert out.returncode == 0, out.stderr[-2000:]
    report = tmp_path / "run" / "report.html"
    assert f"report {report}" in out.stdout and report.exists()
    assert "skipped the analyses" in out.stdout and "snapshot_every_strain = 0" in out.stdout
    text = report.read_text()
    assert text.index("<h2>Results</h2>") < text.index("<h2>Case and sample</h2>")
    assert "Model against the observed curves" in text and "Not in this report" in text
    assert "<td>rock</td>" not in text  # a soil case's report shows no [rock] keys
