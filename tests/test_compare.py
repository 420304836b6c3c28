"""benchmarks/compare.py's bookkeeping: per-algorithm results saved and read back, comparisons
merged over seeds, and ties kept out of the paired tests. No physics: small synthetic results."""

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def compare():
    spec = importlib.util.spec_from_file_location("compare", ROOT / "benchmarks" / "compare.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["compare"] = mod
    spec.loader.exec_module(mod)
    return mod


def _settings(compare, **kw):
    s = dict(compare.DEFAULTS, backend="mujoco", seeds=2, generations=3, population_per_weight=2)
    s.update(kw)
    return s


def _result(num_seeds, offset=0.0):
    rng = np.random.default_rng(int(offset))
    return {"objectives": rng.random((num_seeds, 10, 3)) + offset,
            "fallen": np.zeros((num_seeds, 10), bool),
            "returned": rng.random((num_seeds, 19, 3)),
            "returned_f": rng.random((num_seeds, 19)) + offset,
            "wall": 12.5, "times": [5.0, 4.0, 3.5], "machine": f"box {int(offset)}"}


def test_saved_result_reads_back_and_refuses_other_settings(compare, tmp_path, capsys):
    s = _settings(compare)
    path = tmp_path / "algorithms" / "tchebycheff.npz"
    assert compare.load_result(path, s) is None  # nothing saved yet: run it
    r = _result(2)
    compare.save_result(path, r, s)
    back = compare.load_result(path, s)
    assert set(back) == set(r)
    for k in ("objectives", "fallen", "returned", "returned_f"):
        np.testing.assert_array_equal(back[k], r[k])
    assert back["wall"] == 12.5 and back["times"] == [5.0, 4.0, 3.5]
    assert back["machine"] == "box 0"
    before = path.read_bytes()
    with pytest.raises(SystemExit) as e:
        compare.load_result(path, _settings(compare, seconds=12.0))
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "seconds" in err[0] and str(path) in err[0]
    assert path.read_bytes() == before  # the saved result is left as it was


def test_merge_stacks_seeds_and_refuses_overlap_or_other_budgets(compare, tmp_path):
    for name, seed, seeds, offset in (("a", 0, 2, 0.0), ("b", 5, 1, 1.0)):
        compare.save_result(tmp_path / name / "algorithms" / "moead.npz", _result(seeds, offset),
                            _settings(compare, seed=seed, seeds=seeds))
    merged, settings = compare.merge_results([tmp_path / "a", tmp_path / "b"], ["moead"])
    m = merged["moead"]
    assert m["objectives"].shape == (3, 10, 3) and m["returned_f"].shape == (3, 19)
    np.testing.assert_array_equal(m["objectives"][2], _result(1, 1.0)["objectives"][0])
    assert m["wall"] == 25.0 and len(m["times"]) == 6
    assert m["machine"] == "box 0; box 1"
    assert settings["seeds_from"] == [(0, 2), (5, 1)]

    compare.save_result(tmp_path / "c" / "algorithms" / "moead.npz", _result(1),
                        _settings(compare, seed=1, seeds=1))  # seed 1 is inside a's 0..1
    with pytest.raises(SystemExit) as e:
        compare.merge_results([tmp_path / "a", tmp_path / "c"], ["moead"])
    assert e.value.code == 2
    compare.save_result(tmp_path / "d" / "algorithms" / "moead.npz", _result(1),
                        _settings(compare, seed=9, seeds=1, seconds=12.0))
    with pytest.raises(SystemExit) as e:
        compare.merge_results([tmp_path / "a", tmp_path / "d"], ["moead"])
    assert e.value.code == 2
    with pytest.raises(SystemExit) as e:  # an algorithm that was not run there
        compare.merge_results([tmp_path / "a"], ["cmaes"])
    assert e.value.code == 2
    compare.save_result(tmp_path / "b" / "algorithms" / "cmaes.npz", _result(2),
                        _settings(compare, seed=5, seeds=2))  # b's moead ran 1 seed
    compare.save_result(tmp_path / "a" / "algorithms" / "cmaes.npz", _result(2),
                        _settings(compare, seed=0, seeds=2))
    with pytest.raises(SystemExit) as e:  # the stacked seeds would not line up
        compare.merge_results([tmp_path / "a", tmp_path / "b"], ["moead", "cmaes"])
    assert e.value.code == 2


def test_ties_are_neither_won_nor_lost(compare):
    ga = np.array([[7.2, 10.0, 5.0, 1.0e-5], [7.2, 10.0, 5.0, 1.0e-5]])
    other = ga.copy()
    other[:, 0] += 7.2e-5      # the same standing gait, 1e-5 relative apart: a tie
    other[:, 1] -= 1.0         # 10 % better: a win
    other[:, 2] += 0.5         # 10 % worse: a loss
    other[:, 3] = 3.0e-5       # 3x, but 2e-5 in absolute terms (below TIE_ATOL): a tie
    res = compare.paired_tests({"tchebycheff": ga, "moead": other})["moead"]
    assert (res["wins"], res["losses"], res["ties"]) == (1, 1, 2)
    assert res["sign_test_p"] == 1.0
    # clear differences on every weight vector: all counted
    lost = compare.paired_tests({"tchebycheff": ga, "moead": ga + 1.0})["moead"]
    assert (lost["wins"], lost["losses"], lost["ties"]) == (0, 4, 0)
