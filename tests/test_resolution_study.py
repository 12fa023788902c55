"""The evaluation-resolution table (``aiotlib.experiments.resolution_study``): same deployments,
same activity counts, several grid spacings; its summary against hand-computed differences, and the
files it writes, read back."""

import pandas as pd
import pytest

from aiotlib.config import compose
from aiotlib.experiments import resolution_study as study


def test_summary_is_the_largest_and_mean_absolute_difference_from_the_reference():
    df = pd.DataFrame({
        "scenario": ["a", "a", "a", "b", "b", "b"] * 2,
        "method": ["grid"] * 6 + ["lp"] * 6,
        "resolution_m": [0.2, 0.1, 0.01] * 4,
        "mean_effective_coverage": [0.50, 0.46, 0.45, 0.80, 0.81, 0.80,
                                    0.60, 0.61, 0.60, 0.90, 0.90, 0.97],
    })
    s = study.summarise(df, 0.01).set_index("resolution_m")
    assert list(s.index) == [0.2, 0.1, 0.01]  # coarsest first
    # differences from h = 0.01 at h = 0.2: 0.05, 0.00, 0.00, 0.07; at h = 0.1: 0.01, 0.01, 0.01, 0.07
    assert s.loc[0.2, "max"] == pytest.approx(0.07) and s.loc[0.2, "mean"] == pytest.approx(0.12 / 4)
    assert s.loc[0.1, "max"] == pytest.approx(0.07) and s.loc[0.1, "mean"] == pytest.approx(0.10 / 4)
    assert s.loc[0.01, "max"] == 0.0 and s.loc[0.01, "mean"] == 0.0


def test_the_table_is_computed_once_written_and_read_back(tmp_path, monkeypatch):
    """One small scenario, the grid method, h = 0.5 and 0.25 m: the same counts at both spacings
    (the reference row differs by 0), the markdown's summary row is the difference of the two
    coverages, the CSV holds the table, and a second call reads the store instead of computing."""
    cfg = compose("figures", ["profile=tiny", f"paths.data_dir={tmp_path / 'data'}",
                              f"paths.figures_dir={tmp_path / 'figures'}",
                              "table_configs.resolution_study.methods=[grid]",
                              "table_configs.resolution_study.resolutions_m=[0.5,0.25]",
                              "table_configs.resolution_study.reference_m=0.25",
                              "table_configs.resolution_study.scenarios=[{fov_deg:60.0,f_max:0.1,density:0.05}]"])
    df = study.load_or_compute(cfg, progress=False)
    assert len(df) == 2 and set(df.resolution_m) == {0.5, 0.25} and set(df.method) == {"grid"}
    assert df.mean_effective_coverage.between(0.0, 1.0).all() and (df.n_devices == 20).all()
    coarse, fine = (float(df[df.resolution_m == h].mean_effective_coverage.iloc[0]) for h in (0.5, 0.25))
    text = (tmp_path / "figures" / "resolution_study.md").read_text(encoding="utf-8")
    assert f"| 0.5 | {abs(coarse - fine):.4f} | {abs(coarse - fine):.4f} | `tiny` |" in text
    assert "| 0.25 | 0.0000 | 0.0000 | — |" in text
    assert f"| FoV 60°, f_max 0.1, ρ 0.05 | grid | {coarse:.4f} | {fine:.4f} |" in text
    back = pd.read_csv(tmp_path / "figures" / "resolution_study.csv")
    pd.testing.assert_frame_equal(back[df.columns], df, check_exact=False, rtol=1e-9)

    def must_not_compute(*args, **kwargs):
        raise AssertionError("recomputed a stored part")

    monkeypatch.setattr(study, "compute_part", must_not_compute)
    pd.testing.assert_frame_equal(study.load_or_compute(cfg, progress=False), df)


def test_a_reference_that_is_not_one_of_the_resolutions_is_refused():
    from aiotlib.errors import ConfigError

    cfg = compose("figures", ["profile=tiny", "table_configs.resolution_study.resolutions_m=[0.5,0.25]",
                              "table_configs.resolution_study.reference_m=0.1"])
    with pytest.raises(ConfigError, match=r"table_configs.resolution_study.reference_m=0.1 must be one of resolutions_m"):
        study.validate(cfg)
