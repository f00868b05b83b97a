"""The authors' five folds and the MOS tables of shared/data/tmqa."""
import glob

import numpy as np
import pytest
from tmqa_train.data import normalise_mos, read_mos_table


def fold_files(shared):
    d = shared / "data" / "tmqa" / "folds"
    train = sorted(glob.glob(str(d / "TexturedDB_80%_TrainList_*_k*.csv")))
    test = sorted(glob.glob(str(d / "TexturedDB_20%_TestList_*_k*.csv")))
    return train, test


def test_folds_parse_and_are_model_disjoint(shared):
    train, test = fold_files(shared)
    assert len(train) == 5 and len(test) == 5
    all_stimuli = set(read_mos_table(shared / "data" / "tmqa" / "tmqa_mos.csv"))
    seen_test = []
    for tr, te in zip(train, test):
        assert tr[-6:] == te[-6:]  # same k
        a, b = read_mos_table(tr), read_mos_table(te)
        assert len(a) > 2000 and len(b) > 500
        assert {s.model for s in a.values()}.isdisjoint({s.model for s in b.values()})
        assert set(a).isdisjoint(b) and set(a) | set(b) == all_stimuli
        for s in list(a.values()) + list(b.values()):
            assert 0.0 <= s.mos <= 1.0 and s.vp[0] > 0 and sum(s.vp) > 0
        seen_test += list(b)
    assert len(seen_test) == len(set(seen_test)) == len(all_stimuli) == 3000  # each in one test fold


def test_test_fold_column_matches_fold_files(shared):
    _, test = fold_files(shared)
    table = read_mos_table(shared / "data" / "tmqa" / "tmqa_mos.csv")
    for k, te in enumerate(test):
        assert all(table[name].fold == k for name in read_mos_table(te))


def test_mos_normalisation_matches_raw_file(shared):
    import csv
    with open(shared / "data" / "tmqa" / "TMQ_MOS_raw.csv", newline="") as f:
        raw = {r["stimulus"]: float(r["MOS"]) for r in csv.DictReader(f)}
    norm = read_mos_table(shared / "data" / "tmqa" / "TMQ_MOS_raw.csv")
    _, test = fold_files(shared)
    for te in test:
        for name, s in read_mos_table(te).items():
            assert s.mos == pytest.approx(float(normalise_mos(raw[name])), abs=1e-9)
            assert norm[name].mos == pytest.approx(s.mos, abs=1e-9)
    table = read_mos_table(shared / "data" / "tmqa" / "tmqa_mos.csv")
    got = np.array([table[n].mos for n in raw])
    assert np.max(np.abs(got - normalise_mos(list(raw.values())))) < 1e-9
    # CI of the normalised MOS = raw CI / 4 in both tables
    assert max(abs(table[n].ci - norm[n].ci) for n in raw) < 1e-6
