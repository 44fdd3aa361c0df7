"""A laboratory's export into observed curves (tidem/lab/export.py, `tidem observed import`):
each quirk of a real export is cleaned and reported, each bad file is an error naming it
before anything is written."""
import json

import numpy as np
import pandas as pd
import pytest

from tidem.case import CaseError
from tidem.cli import main
from tidem.lab.export import import_export
from tidem.lab.observed import read_observed

AREA = 0.06 * 0.06  # m2
IMPORT = """box_length = 0.06
box_width = 0.06
min_strain = 0.05
[columns]
shear_disp = {{ name = "Horizontal displacement", unit = "mm" }}
shear_force = {{ name = "Shear load", unit = "{force_unit}" }}
normal_disp = {{ name = "Vertical displacement", unit = "mm", sign = -1 }}
normal_force = {{ name = "Normal load", unit = "N" }}
stage = {{ name = "Stage", shear = "Shear" }}
[[specimen]]
file = "a.csv"
height = 0.025
void_ratio = 0.62
"""


def curve(strain, sigma_kpa, scale=1.0):
    """A dense sand's curve (Pa): a peak of 0.8 x sigma near 2 %, softening to the end."""
    return sigma_kpa * 1e3 * scale * (0.9 * (1 - np.exp(-strain / 0.006)) - 0.25 * np.clip(strain - 0.02, 0, None) / 0.035)


def write_export(path, sigma_kpa=50.0, quirks=True, strain_end=0.055, normal_drift=0.0, scale=1.0):
    """An export as a laboratory writes it (semicolon separated, mm and N, settlement positive),
    with its quirks: 6 consolidation rows, a shear stage restarted after 3 rows, 6 stale rows,
    2 sign glitches near zero."""
    rows = [("Consolidation", 0.0, 0.0, 0.01 * k, sigma_kpa * 1e3 * AREA) for k in range(6)]
    if quirks:
        rows += [("Shear", 0.02 * k, 0.5 * k, 0.06, sigma_kpa * 1e3 * AREA) for k in range(3)]
    strain = np.linspace(0, strain_end, 111)
    for k, (e, tau) in enumerate(zip(strain, curve(strain, sigma_kpa, scale))):
        force = -0.3 if quirks and k in (1, 2) else tau * AREA
        load = sigma_kpa * 1e3 * AREA * (1 + normal_drift * k / len(strain))
        rows.append(("Shear", 60 * e, force, 0.06 - 1e3 * 0.02 * max(e - 0.005, 0), load))
        if quirks and k == 50:
            rows += [rows[-1]] * 6
    pd.DataFrame(rows, columns=["Stage", "Horizontal displacement", "Shear load", "Vertical displacement",
                                "Normal load"]).to_csv(path, index=False, sep=";")


@pytest.fixture
def lab(tmp_path):
    write_export(tmp_path / "a.csv")
    (tmp_path / "import.toml").write_text(IMPORT.format(force_unit="N"))
    return tmp_path


def test_each_quirk_of_an_export_is_cleaned_and_reported(lab):
    _, [specimen] = import_export(lab / "import.toml")
    changes = "; ".join(specimen.changes)
    assert "rows 2-7 before the shearing stage dropped" in changes
    assert "rows 8-10 dropped: the stage restarted on row 11" in changes
    assert "6 stale rows (a reading repeated unchanged) dropped: rows 62-67" in changes
    assert "2 sign glitches near zero" in changes and "set to 0: rows 12-13" in changes
    strain = np.linspace(0, 0.055, 111)
    expected = curve(strain, 50.0)
    expected[1:3] = 0.0  # the glitches, set to 0
    np.testing.assert_allclose(specimen.curve["shear_strain"], strain, atol=1e-12)
    np.testing.assert_allclose(specimen.curve["shear_stress"], expected, rtol=1e-9, atol=1e-9)
    # settlement counted positive in the export: tidem's normal_disp is the rise, 0 at the start
    np.testing.assert_allclose(specimen.curve["normal_disp"], 0.02 * np.clip(strain - 0.005, 0, None), atol=1e-12)
    assert specimen.sigma_kpa == pytest.approx(50.0) and specimen.state == {"void_ratio": 0.62, "height": 0.025}


def test_the_import_writes_an_index_that_reads_back_with_repeats(lab, capsys):
    write_export(lab / "b.csv", scale=1.04, quirks=False)
    write_export(lab / "c.csv", sigma_kpa=200.0)
    (lab / "import.toml").write_text(IMPORT.format(force_unit="N") + '[[specimen]]\nfile = "b.csv"\n'
                                     '[[specimen]]\nfile = "c.csv"\nsigma_kpa = 200\n')
    assert main(["observed", "import", str(lab / "import.toml"), "--out", str(lab / "obs")]) == 0
    observed = read_observed(lab / "obs" / "observed.toml")
    assert sorted(observed.curves) == [50.0, 200.0] and len(observed.repeats[50.0]) == 2
    report = json.loads((lab / "obs" / "import_report.json").read_text())
    assert [r["file"] for r in report] == ["observed_50kPa.csv", "observed_50kPa_2.csv", "observed_200kPa.csv"]
    assert "3 curves; index" in capsys.readouterr().out


@pytest.mark.parametrize("change, message", [
    (lambda t: t.replace('name = "Shear load"', 'name = "Shear force"'), "no column 'Shear force' (columns.shear_force)"),
    (lambda t: t.replace('"Normal load", unit = "N"', '"Normal load", unit = "kgf"'),
     "columns.normal_force unit 'kgf' is unknown; a force is in N, kN, lbf"),
    (lambda t: t.replace("min_strain = 0.05", "min_strain = 0.08"), "shorter than min_strain 0.08"),
])
def test_a_bad_import_file_is_refused_naming_what_is_wrong(tmp_path, change, message):
    write_export(tmp_path / "a.csv")
    (tmp_path / "import.toml").write_text(change(IMPORT).format(force_unit="N"))
    with pytest.raises(CaseError, match=message.replace("(", r"\(").replace(")", r"\)")):
        import_export(tmp_path / "import.toml")


def test_a_bad_export_is_refused_and_nothing_is_written(tmp_path, capsys):
    (tmp_path / "import.toml").write_text(IMPORT.format(force_unit="kN"))  # the load in N read as kN
    write_export(tmp_path / "a.csv")
    assert main(["observed", "import", str(tmp_path / "import.toml"), "--out", str(tmp_path / "obs")]) == 2
    assert "x the normal stress 50 kPa, outside 0.02-3: shear_stress must be in Pa" in capsys.readouterr().err
    assert not (tmp_path / "obs").exists()
    (tmp_path / "import.toml").write_text(IMPORT.format(force_unit="N"))
    write_export(tmp_path / "a.csv", normal_drift=0.2)
    with pytest.raises(CaseError, match="the normal load is not constant during the shear"):
        import_export(tmp_path / "import.toml")
    write_export(tmp_path / "a.csv", quirks=False)
    frame = pd.read_csv(tmp_path / "a.csv", sep=";")
    frame.loc[80, "Horizontal displacement"] = 0.5  # the displacement going back late in the shear
    frame.to_csv(tmp_path / "a.csv", sep=";", index=False)
    with pytest.raises(CaseError, match="the shear displacement goes back on row 82"):
        import_export(tmp_path / "import.toml")


def test_a_model_curve_written_as_a_lab_export_comes_back_through_the_import_with_each_quirk_reported(tmp_path):
    from tidem.lab.lab_export import CONSOLIDATION_ROWS, RESTART_ROWS, write_lab_export
    strain = np.linspace(0, 0.055, 111)
    model = pd.DataFrame({"shear_disp": 0.06 * strain, "shear_strain": strain, "shear_stress": curve(strain, 200.0),
                          "normal_disp": 0.02 * np.clip(strain - 0.005, 0, None)})
    state = {"height": 0.025, "void_ratio": 0.71}
    index = write_lab_export({"DS-200.csv": (model, 200.0, state)}, tmp_path, 0.06, 0.06, 0.05, seed=3)
    _, [specimen] = import_export(index)
    changes = "; ".join(specimen.changes)
    first_shear = CONSOLIDATION_ROWS + 2  # the header is row 1
    assert f"rows 2-{first_shear - 1} before the shearing stage dropped" in changes
    assert f"dropped: the stage restarted on row {first_shear + RESTART_ROWS}" in changes
    assert "stale rows (a reading repeated unchanged) dropped" in changes and "2 sign glitches near zero" in changes
    expected = model["shear_stress"].to_numpy().copy()
    expected[1:3] = 0.0
    # no noise asked: the curve comes back exactly, at the model's own points
    np.testing.assert_allclose(specimen.curve["shear_strain"], strain, atol=1e-12)
    np.testing.assert_allclose(specimen.curve["shear_stress"], expected, rtol=1e-9, atol=1e-6)
    np.testing.assert_allclose(specimen.curve["normal_disp"], model["normal_disp"], atol=1e-12)
    assert specimen.sigma_kpa == pytest.approx(200.0) and specimen.state == state
