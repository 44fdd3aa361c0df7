"""Each process gets a Taichi kernel cache folder of its own (tidem.engine.backend), so that
parallel runs never contend for one cache's lock."""
import os
import subprocess
import sys
from pathlib import Path

from tidem.engine.backend import kernel_cache_folder

HOLD = ("import time; from tidem.engine.backend import kernel_cache_folder; "
        "print(kernel_cache_folder(), flush=True); time.sleep(3)")


def test_live_processes_hold_different_cache_folders():
    workers = [subprocess.Popen([sys.executable, "-c", HOLD], stdout=subprocess.PIPE, text=True) for _ in range(3)]
    folders = [w.stdout.readline().strip() for w in workers]
    mine = kernel_cache_folder()  # while they live; this process holds one more (its init took one before)
    for w in workers:
        w.wait()
    assert len(set(folders + [mine])) == 4 and all(folders)


def test_a_slot_is_free_again_once_its_process_has_ended(tmp_path):
    # slots of their own: the other tests' processes take the session's slots meanwhile
    env = {**os.environ, "TIDEM_KERNEL_CACHE": str(tmp_path / "kernels")}
    first, again = (subprocess.run([sys.executable, "-c", HOLD.replace("time.sleep(3)", "pass")], capture_output=True,
                                   text=True, env=env).stdout.strip() for _ in range(2))
    assert first == again == str(tmp_path / "kernels" / "0")


def test_tidem_kernel_cache_names_the_folder_the_slots_are_made_in(tmp_path, monkeypatch):
    monkeypatch.setenv("TIDEM_KERNEL_CACHE", str(tmp_path / "kernels"))
    folder = kernel_cache_folder()
    assert Path(folder).parent == tmp_path / "kernels" and (Path(folder) / "slot.lock").exists()
