"""The figures of a run (tidem/report/plots.py) from a small synthetic run directory."""
import json

import imageio.v3 as iio
import numpy as np
import pandas as pd
import pytest

from tidem.report import plots


@pytest.fixture
def run_dir(tmp_path):
    strain = np.linspace(0, 0.25, 51)
    tests = []
    for sigma in (10.0, 20.0):
        folder = tmp_path / f"sigma_{sigma:g}"
        (folder / "analysis").mkdir(parents=True)
        tau = sigma * 1e3 * np.tanh(strain / 0.03)
        pd.DataFrame({"step": np.arange(51), "time": strain, "shear_disp": 0.2 * strain, "shear_strain": strain,
                      "shear_stress": tau, "normal_stress": sigma * 1e3, "normal_disp": 0.01 * strain}).to_csv(
            folder / "shear.csv", index=False)
        tests.append({"sigma_n": sigma * 1e3, "peak_shear_stress": float(tau.max())})
        z = np.linspace(0.005, 0.195, 20)
        pd.concat([pd.DataFrame({"shear_strain": s, "z": z, "mean_volumetric_strain": s * np.exp(-((z - 0.1) / 0.03) ** 2),
                                 "particles": 10}) for s in (0.0, 0.1, 0.25)]).to_csv(
            folder / "analysis" / "volumetric_strain_profile.csv", index=False)
        angle = (np.arange(18) + 0.5) * 10.0
        pd.concat([pd.DataFrame({"shear_strain": s, "angle_deg": angle, "contact_share": 1 / 18,
                                 "mean_normal_force": 1 + np.cos(np.radians(2 * (angle - 90 - 180 * s)))})
                   for s in (0.0, 0.1, 0.25)]).to_csv(folder / "analysis" / "rose.csv", index=False)
        x, y = np.meshgrid(np.linspace(0.025, 0.175, 4), np.linspace(0.025, 0.175, 4))
        pd.DataFrame({"x": x.ravel(), "y": y.ravel(), "z_surface": 0.1 + 0.01 * np.sin(20 * x.ravel()),
                      "particles": 5}).to_csv(folder / "analysis" / "shear_surface.csv", index=False)
    (tmp_path / "summary.json").write_text(json.dumps(
        {"tests": tests, "envelope": {"cohesion": 0.0, "friction_deg": 45.0}}))
    return tmp_path


def test_the_shear_curves_have_one_curve_per_normal_stress_and_labelled_axes(run_dir):
    fig = plots.shear_curves(run_dir, run_dir / "curves.png")
    top, bottom = fig.axes
    assert len(top.get_lines()) == 2 and len(bottom.get_lines()) == 2
    assert top.get_ylabel() == "shear stress (kPa)" and bottom.get_xlabel() == "shear strain (%)"
    assert "mm" in bottom.get_ylabel()
    np.testing.assert_allclose(top.get_lines()[1].get_ydata().max(), 20.0 * np.tanh(0.25 / 0.03), rtol=1e-9)


def test_the_envelope_passes_through_the_fitted_line(run_dir):
    fig = plots.envelope(run_dir, run_dir / "envelope.png")
    ax = fig.axes[0]
    points, line = ax.get_lines()
    assert points.get_xdata().tolist() == [10.0, 20.0]
    np.testing.assert_allclose(line.get_ydata(), line.get_xdata(), atol=1e-9)  # c = 0, phi = 45 deg
    assert ax.get_xlabel() == "normal stress (kPa)"


def test_every_figure_is_written_as_an_image(run_dir):
    written = plots.all_plots(run_dir)
    names = sorted(p.name for p in written)
    assert names == sorted(["shear_curves.png", "envelope.png", "volumetric_strain_10kPa.png",
                            "volumetric_strain_20kPa.png", "rose_10kPa.png", "rose_20kPa.png",
                            "shear_surface_10kPa.png", "shear_surface_20kPa.png"])
    for path in written:
        image = iio.imread(path)
        assert image.ndim == 3 and image.shape[0] > 200 and image.shape[1] > 200


def test_the_curves_figure_draws_each_models_curve_beside_its_observed_points(tmp_path):
    """The calibration's fit figures come from the model's curves in memory (a run per stated
    specimen has its own folder): one line per normal stress, the observed points beside it."""
    from tidem.report.plots import curves_figure
    strain = np.linspace(0, 0.05, 11)
    model = {s: pd.DataFrame({"shear_strain": strain, "shear_stress": 600.0 * s * np.tanh(strain / 0.01),
                              "normal_disp": 1e-3 * strain}) for s in (50.0, 200.0)}
    observed = {50.0: model[50.0].assign(shear_stress=lambda f: 1.1 * f["shear_stress"])}
    fig = curves_figure(model, tmp_path / "fit.png", observed=observed)
    top, bottom = fig.axes
    assert [line.get_label() for line in top.lines] == ["50 kPa", "50 kPa observed", "200 kPa"]
    assert len(bottom.lines) == 3 and (tmp_path / "fit.png").stat().st_size > 0
    np.testing.assert_allclose(top.lines[2].get_ydata(), model[200.0]["shear_stress"] / 1e3)
