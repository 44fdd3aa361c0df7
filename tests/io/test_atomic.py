"""Atomic outputs (tidem/io/atomic.py): a failed write leaves the file as it was and names
it; a killed writer's temporary is removed, a live one's never."""
import errno
import os
import subprocess
import sys

import pytest

from tidem.io.atomic import OutputError, atomic_path, atomic_write_text, check_writable, remove_orphaned_temporaries


def test_a_write_that_fails_for_space_names_the_file_and_leaves_it_as_it_was(tmp_path):
    target = tmp_path / "summary.json"
    target.write_text("before")
    with pytest.raises(OutputError, match=rf"cannot write {target}: no space left on the device"):
        with atomic_path(target) as tmp:
            with open(tmp, "w") as fh:
                fh.write("half")
                raise OSError(errno.ENOSPC, "No space left on device")
    assert target.read_text() == "before" and os.listdir(tmp_path) == ["summary.json"]


def test_only_temporaries_of_writers_no_longer_alive_are_removed(tmp_path):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    gone = tmp_path / "sub" / f".shear.csv.{int(dead.stdout)}.abc123.tmp"
    live = tmp_path / f".summary.json.{os.getpid()}.def456.tmp.npz"
    gone.parent.mkdir()
    for path in (gone, live):
        path.write_text("x")
    atomic_write_text(tmp_path / "kept.txt", "whole")
    assert remove_orphaned_temporaries(tmp_path) == [gone]
    assert live.exists() and (tmp_path / "kept.txt").read_text() == "whole"


def test_a_folder_that_is_a_file_is_refused_by_name(tmp_path):
    (tmp_path / "plain").write_text("")
    with pytest.raises(OutputError, match="is not a folder"):
        check_writable(tmp_path / "plain" / "out")
