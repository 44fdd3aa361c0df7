"""The reference pages are the code's (docs/make_reference.py): regenerating them changes
nothing, every case key has its meaning written under it in tidem/case.py, and the example
observed index in docs/reference/examples/ reads as the docs say."""
from dataclasses import fields

import pytest

from tidem.case import RANGES, SECTIONS
from tidem.lab.observed import read_observed

from tests.test_doc_tables import ROOT, docs_script

reference = docs_script("make_reference")


def test_the_generated_pages_are_what_the_code_gives():
    assert reference.update(check=True) == [], "run: python docs/make_reference.py"


def test_every_case_key_has_a_range_and_a_meaning_in_the_reference():
    page = reference.case_file_page()
    for section, cls in SECTIONS.items():
        docs = reference.key_docs(cls)
        for f in fields(cls):
            assert f.name in RANGES[section], f"[{section}] {f.name} has no allowed range"
            assert docs.get(f.name), f"[{section}] {f.name} has no docstring under it in tidem/case.py"
            assert f"| `{f.name}` |" in page


def test_the_command_line_page_lists_every_subcommand():
    page = reference.command_line_page()
    for command in ("run", "sample", "analyze", "render", "gallery", "sweep", "calibrate", "crosscheck", "study",
                    "bench", "gap twin", "gap diagnose", "gap validate", "observed import", "observed check"):
        assert f"## `python -m tidem {command}`" in page


def test_the_example_observed_index_reads_with_its_states():
    observed = read_observed(ROOT / "docs" / "reference" / "examples" / "observed.toml")
    assert sorted(observed.curves) == [20.0, 40.0]
    assert (observed.box_length, observed.box_width) == (0.1, 0.1)
    assert observed.specimens[20.0] == {"void_ratio": 0.62, "height": 0.1}
    for sigma, curve in observed.curves.items():  # strains increasing, stresses in Pa (a sand's stress ratio)
        assert curve["shear_strain"].is_monotonic_increasing
        assert 0.3 < curve["shear_stress"].max() / (1e3 * sigma) < 1.5


def test_the_tutorials_example_export_imports_with_its_quirks_cleaned():
    from tidem.lab.export import import_export
    _, specimens = import_export(ROOT / "docs" / "tutorial" / "lab-example" / "import.toml")
    assert [s.sigma_kpa for s in specimens] == pytest.approx([50, 50, 200, 350])
    assert all(s.curve["shear_strain"].iloc[-1] >= 0.05 for s in specimens)
    assert any("restarted" in c for c in specimens[0].changes) and any("stale" in c for c in specimens[1].changes)
