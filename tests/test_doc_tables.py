"""The README's and docs/ result tables are the result files' (docs/tables.py): regenerating
them from the committed files changes nothing, and a file without its stamp is refused."""
import importlib.util
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def docs_script(name: str):
    """A script of docs/ (not a package) loaded as a module."""
    spec = importlib.util.spec_from_file_location(f"docs_{name}", ROOT / "docs" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


tables = docs_script("tables")


def test_every_table_is_what_the_result_files_give():
    assert tables.update(check=True) == [], "run: python docs/tables.py"


def test_each_table_row_names_the_version_and_date_it_was_measured_at():
    suite = json.loads(tables.SUITE.read_text())
    assert f"{suite['measured']['date']}, tidem {suite['measured']['version']}" in tables.suite_table()
    for case in tables.seed_cases():
        stamp = tables.seeds(case)["measured"]
        assert f"{stamp['date']}, tidem {stamp['version']}" in tables.results_table()
    if "shear_tests" in suite:
        stamp = suite["shear_tests"]["measured"]
        assert f"{stamp['date']}, tidem {stamp['version']}" in tables.shear_test_table()


def test_a_result_without_its_stamp_or_a_file_without_the_block_is_refused(tmp_path):
    bare = tmp_path / "bare.json"
    bare.write_text(json.dumps({"tests": []}))
    with pytest.raises(ValueError, match="no 'measured' stamp"):
        tables.load(bare)
    with pytest.raises(ValueError, match="no '<!-- table results -->'"):
        tables.rewritten("# a page\n", "results", "| a |", "page.md")
    text = "a\n<!-- table t -->\nold\nrows\n<!-- end t -->\nb\n"
    assert tables.rewritten(text, "t", "new", "x.md") == "a\n<!-- table t -->\nnew\n<!-- end t -->\nb\n"
