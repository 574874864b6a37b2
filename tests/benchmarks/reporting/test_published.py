"""The published reference data shipped in benchmarks/reporting/reference (no ../shared needed)."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.reporting import published


def test_tasse_class_means_of_ms_and_hs_equal_the_seed_ss_and_hs_columns():
    seed = published.seed_table1()
    means = published.tasse_class_means("auc")
    classes = published.shrec_class_order()
    assert len(classes) == 20
    for published_column, seed_column in (("MS", "SS"), ("HS", "HS")):
        ours = means.loc[classes, published_column].to_numpy()
        # round half away from zero as a table does (0.565 -> 0.57)
        rounded = np.floor(ours * 100 + 0.5) / 100
        np.testing.assert_allclose(rounded, seed.loc[classes, seed_column].to_numpy(), atol=1e-9,
                                   err_msg=f"{published_column} vs seed {seed_column}")


def test_400_model_means_are_the_protocol_numbers():
    expected = {
        "auc": {"RS": 0.500, "CS": 0.607, "LS": 0.628, "MS": 0.569, "PS": 0.608, "HS": 0.589},
        "nss": {"CS": 0.877, "LS": 0.983, "MS": 0.503, "PS": 0.809, "HS": 0.950},
        "lcc": {"CS": 0.432, "LS": 0.481, "MS": 0.285, "PS": 0.370, "HS": 0.447},
    }
    for metric, columns in expected.items():
        table = published.tasse_per_model(metric)
        assert len(table) == 400
        assert list(table.index[:2]) == ["1", "2"]
        for column, value in columns.items():
            assert table[column].mean() == pytest.approx(value, abs=5e-4), (metric, column)


def test_classes_follow_the_id_blocks_of_shrec():
    table = published.tasse_per_model("auc")
    assert table.loc["1", "class"] == "human"
    assert table.loc["261", "class"] == "spring"
    assert table.loc["400", "class"] == "four-legs"
    assert (table.groupby("class").size() == 20).all()


def test_published_columns_are_labelled_by_source():
    auc = published.published_columns("auc")
    assert "Ours (seed Table 1)" in auc.columns and "LS (Tasse 2016)" in auc.columns
    assert auc.loc["Average", "Ours (seed Table 1)"] == pytest.approx(0.61)
    nss = published.published_columns("nss")
    assert not any("seed" in c for c in nss.columns)  # the seed published AUC only
    with pytest.raises(ValueError, match="metric"):
        published.tasse_per_model("emd")


def test_shipped_files_match_the_shared_originals(shared_data):
    header = (shared_data / "tasse2016/results/all_auc.csv").read_text().splitlines()
    columns = header[0][2:].split(";")
    first = dict(zip(columns, map(float, header[1].split(";")), strict=True))
    row = published.tasse_per_model("auc").loc["1"]
    for ours, theirs in (("RS", "RS"), ("MS", "MS"), ("HS", "HS:1:0")):
        assert row[ours] == pytest.approx(first[theirs], rel=1e-9)
    seed = (shared_data / "seed_table1.csv").read_text()
    assert seed == (published.REFERENCE_DIR / "seed_table1.csv").read_text()


def test_shipped_scan_means_are_the_per_model_means_of_the_shared_originals(shared_data):
    results = shared_data / "tasse2016/results"
    for metric, name in (("auc", "scans_auc.csv"), ("nss", "scans_nss.csv"),
                         ("lcc", "scans_cc.csv")):
        assert (results / name).read_text().splitlines()[0] == "# RS;CS;LS;MS;PS"
        per_scan = np.loadtxt(results / name, delimiter=";")
        shipped = published.tasse_scan_means(metric)
        assert list(shipped.index) == [str(i) for i in range(1, 401)]
        expected = per_scan.reshape(400, 12, 5).mean(axis=1)
        np.testing.assert_allclose(shipped[list(published.TASSE_SCAN_COLUMNS)], expected,
                                   rtol=1e-9, atol=1e-12)
    # model-major row order: a model's scans score like the model itself
    scans, whole = published.tasse_scan_means("auc"), published.tasse_per_model("auc")
    for method in ("CS", "LS", "PS"):
        assert np.corrcoef(scans[method], whole.loc[scans.index, method])[0, 1] > 0.6
    assert (scans["class"] == whole.loc[scans.index, "class"]).all()
