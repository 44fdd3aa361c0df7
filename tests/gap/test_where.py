"""Where the gap lies (tidem/gap/where.py) and its scale (tidem/gap/scatter.py)."""
import numpy as np
import pandas as pd
import pytest

from tidem.gap.scatter import FLOOR, gap_scale, noise_std, seed_null_gaps, seed_null_residuals, seed_statistics
from tidem.gap.where import gap_index, gap_table, part_of, where_summary


def test_the_table_ranks_gaps_in_scatter_units():
    model = {"peak@10": 20e3, "residual@10": 15e3, "cohesion": 4e3, "window_0.24_0.48@10": 18e3,
             "peak_position@10": 0.05}
    scale = {"peak@10": 1e3, "residual@10": 2e3, "cohesion": 1e3, "window_0.24_0.48@10": 1e3,
             "peak_position@10": 0.01}
    observed = {"peak@10": 25e3, "residual@10": 14e3, "cohesion": 4.5e3, "window_0.24_0.48@10": 18e3,
                "peak_position@10": 0.04}
    table = gap_table(observed, model, scale)
    assert list(table["feature"][:3]) == ["peak", "peak_position", "residual"]
    assert table["z"].iloc[0] == pytest.approx(5.0)
    # beyond Z_CAP = 4 a feature counts linearly (Huber): the peak's z = 5 counts 2 x 4 x 5 - 16 = 24
    assert gap_index(dict(zip(table["feature"], table["z"]))) == pytest.approx(np.sqrt((24 + 1 + 0.25 + 0.25) / 5))
    # observed peak at 0.04 of the end strain: the window 0.24-0.48 lies after it
    assert table.set_index("feature").loc["window_0.24_0.48", "part"] == "post-peak"
    summary = where_summary(table)
    assert next(iter(summary["by_part"])) == "peak"


def test_parts_of_the_curve():
    observed = {"peak_position@10": 0.3}  # of the end strain
    assert part_of("window_0_0.08@10", observed) == "pre-peak"
    assert part_of("window_0.24_0.48@10", observed) == "peak"
    assert part_of("window_0.48_0.8@10", observed) == "post-peak"
    assert part_of("friction_deg", observed) == "envelope"


def test_seed_scatter_is_pooled_over_the_normal_stresses_and_floored():
    mean, std = seed_statistics([{"peak@10": 9.0, "peak@20": 18.0, "cohesion": 1.0, "residual@10": 5.0},
                                 {"peak@10": 11.0, "peak@20": 22.0, "cohesion": 3.0, "residual@10": 5.0}])
    assert mean["peak@10"] == 10.0 and std["peak@10"] == pytest.approx(np.sqrt(2.0))
    scale = gap_scale(mean, std, {}, seeds=2)
    # the same coefficient of variation at both stresses: sqrt(2)/10; one more draw: x sqrt(1 + 1/2)
    assert scale["peak@10"] == pytest.approx(np.sqrt(1.5) * np.sqrt(2.0))
    assert scale["peak@20"] == pytest.approx(np.sqrt(1.5) * 2 * np.sqrt(2.0))
    assert scale["cohesion"] == pytest.approx(np.sqrt(1.5) * np.sqrt(2.0))    # not pooled
    assert scale["residual@10"] == pytest.approx(FLOOR * 5.0)                  # no scatter: the floor
    # pooled: 10 % at one stress and 30 % at the other give an RMS of sqrt(5) x 10 %
    mean2, std2 = {"peak@10": 10.0, "peak@20": 20.0}, {"peak@10": 1.0, "peak@20": 6.0}
    assert gap_scale(mean2, std2, {}, seeds=1000)["peak@10"] == pytest.approx(10 * np.sqrt(0.05), rel=1e-3)


def test_noise_scatter_grows_with_the_noise():
    strain = np.arange(0.0, 0.2501, 0.0025)
    curve = pd.DataFrame({"shear_strain": strain, "shear_stress": 2e4 * np.tanh(strain / 0.02),
                          "normal_disp": 1e-3 * strain})
    small, large = (noise_std({10.0: curve}, n, 0.2)["residual@10"] for n in (0.01, 0.04))
    assert noise_std({10.0: curve}, 0.0, 0.2)["residual@10"] == 0.0
    # the residual is a mean of ~10 smoothed points: its noise scales with the noise level
    assert large / small == pytest.approx(4.0, rel=0.35)


def seed_curves(peak_kpa, strain_scale):
    """Analytic curves at 10 and 20 kPa: tanh rise to the peak (kPa x sigma / 10), slight softening."""
    strain = np.arange(0.0, 0.2501, 0.0025)
    return {s: pd.DataFrame({"shear_strain": strain, "normal_disp": 1e-3 * strain * s / 10,
                             "shear_stress": 1e3 * peak_kpa * s / 10 * np.tanh(strain / strain_scale)
                             * (1 - 0.5 * strain)}) for s in (10.0, 20.0)}


def test_each_seeds_null_gap_is_its_gap_against_the_others_and_an_outlier_seed_stands_out():
    rng = np.random.default_rng(1)
    seeds = [seed_curves(20 * (1 + 0.05 * rng.standard_normal()), 0.02 * (1 + 0.05 * rng.standard_normal()))
             for _ in range(5)]
    typical = seed_null_gaps(seed_null_residuals(seeds, [10.0], 0.0, 0.2))
    assert len(typical) == 5 and max(typical) < 3.0  # 5 % scatter in every feature: one more draw
    outlier = seeds[:4] + [seed_curves(30.0, 0.06)]  # 50 % stronger, three times slower to peak
    gaps = seed_null_gaps(seed_null_residuals(outlier, [10.0], 0.0, 0.2))
    assert np.argmax(gaps) == 4 and gaps[4] > 2 * max(typical)
    # identical seeds: the scale is the 1 % floor and every gap is zero
    assert seed_null_gaps(seed_null_residuals([seed_curves(20.0, 0.02)] * 3, [10.0], 0.0, 0.2)) == [0.0, 0.0, 0.0]
