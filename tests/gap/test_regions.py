"""Region features (tidem/gap/regions.py): the end-of-shear height profile of synthetic
snapshots, its layers, the observed-profile round trip and the scale of a region feature
(tidem/gap/scatter.py)."""
import numpy as np
import pandas as pd
import pytest

from tidem.case import CaseError
from tidem.gap.features import features_of, unit_of
from tidem.gap.regions import (REGION_LAYERS, layer_profile, particle_profile, read_profile,
                               region_features)
from tidem.gap.scatter import REGION_FLOOR, gap_scale
from tidem.gap.where import gap_table, where_summary
from tidem.lab.observed import read_observed


def sheared_snapshots(n=600, up=0.012, low=-0.008, seed=0):
    """Free spheres in a 0.1 m high sample, shear plane at 0.05 m; those above it move with
    the upper box (+up) and turn by 0.3 rad about y, those below move with the lower (low)."""
    rng = np.random.default_rng(seed)
    z = rng.uniform(0.0, 0.1, n)
    position = np.column_stack([rng.uniform(0, 0.1, n), rng.uniform(0, 0.1, n), z])
    above = z > 0.05
    box = {"width": 0.1, "floor_z": 0.0, "platen_z": 0.1, "shear_plane_z": 0.05}
    common = {"radius": np.full(n, 0.004), "clump": np.full(n, -1), "clump_position": np.zeros((0, 3)),
              "clump_rotation": np.zeros((0, 3)), "clump_volume": np.zeros(0)}
    start = {**common, **box, "position": position, "rotation": np.zeros((n, 3)),
             "upper_x": np.array([0.0, 0.1]), "lower_x": np.array([0.0, 0.1])}
    moved = position.copy()
    moved[:, 0] += np.where(above, up, low)
    turn = np.zeros((n, 3))
    turn[above, 1] = -0.3
    end = {**common, **box, "position": moved, "rotation": turn, "upper_x": np.array([up, 0.1 + up]),
           "lower_x": np.array([low, 0.1 + low])}
    return start, end


def test_the_profile_of_two_rigid_halves_is_a_step():
    profile = particle_profile(*sheared_snapshots())
    assert len(profile) == 600 and profile["z_rel"].between(-0.5, 0.5).all()
    layers = region_features(profile)
    half = REGION_LAYERS // 2
    for k in range(REGION_LAYERS):
        moved_up = k >= half
        assert layers[f"region_disp_ratio_{k}"] == pytest.approx(1.0 if moved_up else 0.0, abs=1e-12)
        assert layers[f"region_rotation_{k}"] == pytest.approx(0.3 if moved_up else 0.0, abs=1e-12)


def test_a_layer_profile_gives_the_same_features_and_reads_back(tmp_path):
    profile = particle_profile(*sheared_snapshots(seed=1))
    markers = layer_profile(profile)
    assert len(markers) == REGION_LAYERS
    assert region_features(markers) == pytest.approx(region_features(profile))
    markers.to_csv(tmp_path / "profile.csv", index=False)
    pd.DataFrame({"shear_strain": [0.0, 0.1], "shear_stress": [0.0, 1e4]}).to_csv(tmp_path / "c.csv", index=False)
    (tmp_path / "obs.toml").write_text('box_length = 0.1\nbox_width = 0.1\n[[curve]]\nsigma_kpa = 20\n'
                                       'file = "c.csv"\nprofile = "profile.csv"\n')
    observed = read_observed(tmp_path / "obs.toml")
    features = features_of(observed.curves)
    assert features["region_rotation_5@20"] == pytest.approx(0.3)
    assert unit_of("region_rotation_5@20") == "rad" and unit_of("region_disp_ratio_0@20") == "-"


def test_a_profile_without_its_columns_is_an_error_naming_them(tmp_path):
    pd.DataFrame({"height": [0.0]}).to_csv(tmp_path / "p.csv", index=False)
    with pytest.raises(ValueError, match="z_rel"):
        read_profile(tmp_path / "p.csv")
    pd.DataFrame({"shear_strain": [0.0, 0.1], "shear_stress": [0.0, 1e4]}).to_csv(tmp_path / "c.csv", index=False)
    (tmp_path / "obs.toml").write_text('box_length = 0.1\nbox_width = 0.1\n[[curve]]\nsigma_kpa = 20\n'
                                       'file = "c.csv"\nprofile = "p.csv"\n')
    with pytest.raises(CaseError, match="disp_ratio"):
        read_observed(tmp_path / "obs.toml")


def test_a_region_feature_near_zero_keeps_an_absolute_scale():
    """A layer that moves with the lower box has a displacement ratio near 0: its scale is the
    seeds' standard deviation itself, never a fraction of the mean."""
    mean = {"region_disp_ratio_0@20": 1e-4, "region_disp_ratio_0@40": 2e-4, "peak@20": 1e4}
    std = {"region_disp_ratio_0@20": 0.02, "region_disp_ratio_0@40": 0.04, "peak@20": 1e3}
    scale = gap_scale(mean, std, {}, seeds=4)
    rms = np.sqrt((0.02 ** 2 + 0.04 ** 2) / 2) * np.sqrt(1.25)
    assert scale["region_disp_ratio_0@20"] == pytest.approx(rms)
    assert gap_scale({"region_rotation_1@20": 0.0}, {"region_rotation_1@20": 0.0}, {}, 4)[
        "region_rotation_1@20"] == REGION_FLOOR
    assert scale["peak@20"] == pytest.approx(1e3 * np.sqrt(1.25))


def test_the_where_table_names_the_layer_of_a_region_gap():
    observed = {"region_rotation_3@20": 0.5, "region_rotation_0@20": 0.01, "peak@20": 1.0e4}
    model = {"region_rotation_3@20": 0.2, "region_rotation_0@20": 0.01, "peak@20": 1.0e4}
    scale = {"region_rotation_3@20": 0.05, "region_rotation_0@20": 0.05, "peak@20": 1e3}
    table = gap_table(observed, model, scale)
    assert table.iloc[0]["region"] == "z/H +0.00..+0.17" and table.iloc[0]["part"] == "region"
    summary = where_summary(table)
    assert list(summary["by_region"])[0] == "z/H +0.00..+0.17" and summary["by_region"]["z/H +0.00..+0.17"] == pytest.approx(6.0)
