"""The self-contained run report (tidem/report/html.py)."""
import base64
import json

from tidem.report.html import warnings_of, write_report

SUMMARY = {
    "case": "tiny", "settings": {"box": {"length": 0.1}},
    "sample": {"void_ratio_reached": False, "void_ratio": 0.8, "void_ratio_target": 0.4},
    "tests": [{"sigma_n": 10e3, "peak_shear_stress": 8e3, "strain_at_peak": 0.05, "residual_shear_stress": 6e3,
               "max_dilation": 0.001, "servo_error_max": 0.03, "inertial_number": 1e-3,
               "analysis": {"rotation_zone_width": None, "dilation_zone_width": 0.05, "mean_soil_diameter": 0.02,
                            "anisotropy_peak_strain": 0.1, "shear_surface": {"std_z": 0.004}}},
              {"sigma_n": 20e3, "peak_shear_stress": 15e3, "strain_at_peak": 0.05, "residual_shear_stress": 11e3,
               "max_dilation": 0.0008, "servo_error_max": 1e-4, "inertial_number": 2e-3}],
    "envelope": {"cohesion": 1e3, "friction_deg": 35.0, "r2": 1.0, "points": 2},
}


def test_warnings_name_what_is_wrong():
    found = warnings_of(SUMMARY)
    assert any("void ratio 0.800 did not reach the target 0.4" in w for w in found)
    assert any(w.startswith("10 kPa: the servo error reached 3.0e-02") for w in found)
    assert any(w.startswith("20 kPa: inertial number 2.0e-03") for w in found)
    assert any("no rotation zone was found" in w for w in found)
    assert any("rests on 2 normal stresses" in w for w in found)
    assert len(found) == 5
    soft = {**SUMMARY, "tests": [{**SUMMARY["tests"][1], "largest_overlap": 0.12}]}
    assert any("overlap by 12.0 % of a radius" in w and "raise [soil] young_mpa" in w for w in warnings_of(soft))
    assert len(warnings_of({**SUMMARY, "tests": [{**SUMMARY["tests"][1], "largest_overlap": 0.08}]})) == 3


def test_the_report_is_one_file_with_its_pictures_inlined(tmp_path):
    (tmp_path / "summary.json").write_text(json.dumps(SUMMARY))
    (tmp_path / "plots").mkdir()
    png = b"\x89PNG\r\n\x1a\nfake"
    (tmp_path / "plots" / "shear_curves.png").write_bytes(png)
    text = write_report(tmp_path).read_text()
    assert f"data:image/png;base64,{base64.b64encode(png).decode()}" in text
    assert "c = 1.00 kPa, phi = 35.0 deg" in text and "void ratio 0.800" in text
    assert "src=\"http" not in text and "<link" not in text  # nothing to fetch
