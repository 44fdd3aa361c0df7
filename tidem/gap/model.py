"""The model's runs for a diagnosis: the base case at several packing seeds, and with an
effect switched on, all through the sweep executor (local processes or Dask, cached by
the run's key, so a diagnosis stopped half way resumes and validations share runs)."""
from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from tidem.gap.features import features_of
from tidem.gap.regions import layer_profile, run_profile
from tidem.lab.specimen import read_curve, sweep_curves
from tidem.sweep.spec import RunSpec

# diagnosis runs need curves only: no particle snapshots; or, when profiles are observed,
# the first and the last (tidem/gap/regions.py)
QUIET_OVERRIDES = {"test.snapshot_every_strain": 0.0}
FIELD_OVERRIDES = {"test.snapshot_every_strain": 0.5}


def output_overrides(fields: bool) -> dict:
    """The snapshot setting of a diagnosis run: none, or the start and end of the shear."""
    return FIELD_OVERRIDES if fields else QUIET_OVERRIDES


class ModelRuns:
    """Runs of `case_data` (+ `base_overrides`) at `sigmas` (kPa), cached under `cache`, each
    observed specimen's sample built to its stated state (`specimens`, the overrides of
    tidem/lab/specimen.py); with `fields`, each curve carries its run's end-of-shear profile
    (frame.attrs["profile"]); every curve carries its sample's report (attrs["sample"])."""

    def __init__(self, case_data: dict, sigmas: list[float], cache: Path, jobs: int | None = None,
                 scheduler: str | None = None, base_overrides: dict | None = None, progress=None,
                 fields: bool = False, specimens: dict | None = None):
        self.case_data, self.sigmas, self.cache = case_data, sorted(sigmas), Path(cache)
        self.jobs, self.scheduler, self.progress = jobs, scheduler, progress
        self.base_overrides = {**output_overrides(fields), **(base_overrides or {})}
        self.specimens = specimens or {}
        self.case = RunSpec(case_data, self.base_overrides, tuple(self.sigmas)).case()
        self.simulations = 0  # runs done by this object (not found in the cache)

    def curves(self, variants: list[tuple[dict, int]]) -> list[dict[float, pd.DataFrame]]:
        """Curves {sigma_kpa: shear.csv frame} of each (overrides, seed), run in one batch."""
        runs = [({**self.base_overrides, **overrides, **({} if seed is None else {"test.seed": int(seed)})},
                 tuple(self.sigmas)) for overrides, seed in variants]
        curves, new = sweep_curves(self.case_data, runs, self.specimens, self.cache, self.jobs, self.scheduler,
                                   self.progress, read=self._curve)
        self.simulations += new
        return curves

    @staticmethod
    def _curve(sigma_dir: Path) -> pd.DataFrame:
        """A run's shear.csv, with its profile as one marker per layer (the same region
        features as every particle's, and small: frames copy their attrs) and its sample's
        report."""
        frame = read_curve(sigma_dir)
        profile = run_profile(sigma_dir)
        frame.attrs["profile"] = layer_profile(profile) if profile is not None else None
        frame.attrs["sample"] = json.loads((sigma_dir.parent / "summary.json").read_text())["sample"]
        return frame

    def features(self, curves: dict[float, pd.DataFrame], sigmas: list[float]) -> dict[str, float]:
        """features_of the curves at `sigmas` (the envelope of those alone)."""
        return features_of({s: curves[s] for s in sigmas}, self.case.box.length)
