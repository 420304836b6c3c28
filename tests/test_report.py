"""Tests of mjx_gait.app.report on synthetic data (the paper's own Table 1); no physics."""

import csv
import math

import numpy as np
import pytest

from mjx_gait.app import figures, report
from mjx_gait.sim.genome import GENES, LOWER, UPPER
from mjx_gait.opt.scalarize import PAPER_NAMES, PAPER_REFERENCE, PAPER_WEIGHTS, paper_table

TABLE = paper_table()
NAMES = [row.name for row in TABLE]
HEADER = "name,w_a,w_v,w_wsm,vibration,velocity,wsm,fx,A_FL,A_HL,K_FL,K_HL,O_FL,O_HL,w_sw"


def synthetic(num_seeds=None):
    """The paper's Table 1 as "our" results: weights (19, 3), objectives (19, 3), fx (19,),
    genomes (19, 7) in the box; with ``num_seeds``, per-seed copies (S, 19, ...) jittered."""
    rng = np.random.default_rng(0)
    weights = np.array(PAPER_WEIGHTS, np.float64)
    objectives = np.stack([row.objectives for row in TABLE])
    fx = np.array([row.fx for row in TABLE])
    genomes = rng.uniform(LOWER, UPPER, (len(NAMES), len(GENES)))
    if num_seeds is None:
        return weights, objectives, fx, genomes
    scale = np.array([0.01, 5.0, 2.0])
    obj_s = objectives + rng.normal(size=(num_seeds, *objectives.shape)) * scale
    fx_s = fx + rng.normal(size=(num_seeds, len(NAMES)))
    gen_s = np.broadcast_to(genomes, (num_seeds, *genomes.shape)).copy()
    return weights, obj_s, fx_s, gen_s


def read_csv(path):
    with open(path, newline="") as fh:
        return list(csv.reader(fh))


def md_row(text, name):
    """Cells of the first Markdown table row of ``text`` whose first cell is ``name``."""
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if line.startswith("|") and cells[0] == name:
            return cells
    raise AssertionError(f"no row {name}")


def test_results_csv_round_trips(tmp_path):
    weights, objectives, fx, genomes = synthetic()
    report.write_results(tmp_path, NAMES, weights, objectives, fx, genomes, PAPER_REFERENCE)
    rows = read_csv(tmp_path / "results.csv")
    assert ",".join(rows[0]) == HEADER
    assert len(rows) == 1 + 19
    assert [r[0] for r in rows[1:]] == list(PAPER_NAMES)
    values = np.array([[float(v) for v in r[1:]] for r in rows[1:]])
    expected = np.concatenate([weights, objectives, fx[:, None], genomes], axis=1)
    # '%.6g' keeps 6 significant digits: relative error <= 5e-6.
    np.testing.assert_allclose(values, expected, rtol=5e-6, atol=1e-12)
    assert rows[16][1:4] == ["0.333333"] * 3  # T16, W = (1/3, 1/3, 1/3)


def test_results_md_has_paper_columns(tmp_path):
    weights, objectives, fx, genomes = synthetic()
    objectives[1, 1] = 120.04  # our T2 velocity, to tell it from the paper's 138.5492
    report.write_results(tmp_path, NAMES, weights, objectives, fx, genomes, PAPER_REFERENCE)
    text = (tmp_path / "results.md").read_text()
    for name in NAMES:
        md_row(text, name)
    # | T | w_a w_v w_wsm | ours: vib vel wsm f(x) | paper: vib vel wsm f(x) |
    t2 = md_row(text, "T2")
    assert len(t2) == 12
    assert t2[5] == "120.0" and t2[9] == "138.5"
    assert t2[8] == "0.1213"  # the paper's T2 vibration, g
    assert "mm/s" in text and "(g)" in text and "(mm)" in text
    assert "F = (0, -150, -65)" in text
    # The paper's inconsistent f(x) rows are named and marked.
    for name in ("T5", "T6", "T17", "T18"):
        assert name in text.split("inconsistent")[1]
        assert md_row(text, name)[-1].endswith("†")
    assert not md_row(text, "T4")[-1].endswith("†")
    # Genome table with units, one row per T.
    genome_part = text.split("## Genomes")[1]
    assert "A_FL (deg)" in genome_part and "w_sw (rad/s)" in genome_part
    assert md_row(genome_part, "T19")[1] == f"{genomes[18, 0]:.2f}"


def test_results_md_custom_weights_have_no_paper_values(tmp_path):
    weights, objectives, fx, genomes = synthetic()
    names = ["T2", "mine"]
    w = np.array([[0.1, 0.8, 0.1], [0.0, 1.0, 0.0]])  # T2 with other weights; a new name
    report.write_results(tmp_path, names, w, objectives[:2], fx[:2], genomes[:2],
                         PAPER_REFERENCE)
    text = (tmp_path / "results.md").read_text()
    for name in names:
        assert md_row(text, name)[8:] == ["—"] * 4
    assert "138.5" not in text.split("## Genomes")[0].split("|---")[1]


def test_paper_weights_rounded_to_four_decimals_still_match(tmp_path):
    # The paper prints T16's weights as 0.3333.
    weights, objectives, fx, genomes = synthetic()
    w = np.full((1, 3), 0.3333)
    report.write_results(tmp_path, ["T16"], w, objectives[15:16], fx[15:16], genomes[15:16],
                         PAPER_REFERENCE)
    assert md_row((tmp_path / "results.md").read_text(), "T16")[9] == "103.6"


def test_shape_mismatch_is_an_error(tmp_path):
    weights, objectives, fx, genomes = synthetic()
    with pytest.raises(ValueError, match="objectives"):
        report.write_results(tmp_path, NAMES, weights, objectives[:5], fx, genomes,
                             PAPER_REFERENCE)


def test_seed_results(tmp_path):
    weights, objectives, fx, genomes = synthetic()
    report.write_results(tmp_path, NAMES, weights, objectives, fx, genomes, PAPER_REFERENCE)
    _, obj_s, fx_s, gen_s = synthetic(num_seeds=3)
    report.write_seed_results(tmp_path, NAMES, weights, obj_s, fx_s, gen_s)
    rows = read_csv(tmp_path / "results_seeds.csv")
    assert rows[0] == ["name", "seed", "w_a", "w_v", "w_wsm", "vibration", "velocity", "wsm",
                       "fx", *GENES]
    assert len(rows) == 1 + 57
    assert [(r[0], r[1]) for r in rows[1:4]] == [("T1", "0"), ("T1", "1"), ("T1", "2")]
    t7_seed2 = rows[1 + 6 * 3 + 2]
    assert t7_seed2[:2] == ["T7", "2"]
    np.testing.assert_allclose([float(v) for v in t7_seed2[5:9]],
                               [*obj_s[2, 6], fx_s[2, 6]], rtol=5e-6)

    text = (tmp_path / "results.md").read_text()
    assert text.count("## Over seeds") == 1
    assert "## Genomes" in text  # write_results' part is kept
    seeds_part = text.split("## Over seeds")[1]
    # T2 velocity: mean ± sample std over the 3 seeds, 1 decimal.
    v = obj_s[:, 1, 1]
    assert md_row(seeds_part, "T2")[5] == f"{v.mean():.1f} ± {v.std(ddof=1):.1f}"
    assert md_row(seeds_part, "T2")[-1] == "3/3"

    # Calling it again replaces the section instead of adding a second one.
    report.write_seed_results(tmp_path, NAMES, weights, obj_s, fx_s, gen_s)
    assert (tmp_path / "results.md").read_text().count("## Over seeds") == 1


def test_seed_results_leave_out_non_finite_seeds(tmp_path):
    weights, objectives, fx, genomes = synthetic()
    report.write_results(tmp_path, NAMES, weights, objectives, fx, genomes, PAPER_REFERENCE)
    _, obj_s, fx_s, gen_s = synthetic(num_seeds=3)
    fx_s[0, 0] = np.inf
    report.write_seed_results(tmp_path, NAMES, weights, obj_s, fx_s, gen_s)
    seeds_part = (tmp_path / "results.md").read_text().split("## Over seeds")[1]
    assert md_row(seeds_part, "T1")[-1] == "2/3"
    assert read_csv(tmp_path / "results_seeds.csv")[1][8] == "inf"


def test_single_seed_writes_csv_only(tmp_path):
    weights, objectives, fx, genomes = synthetic()
    report.write_results(tmp_path, NAMES, weights, objectives, fx, genomes, PAPER_REFERENCE)
    _, obj_s, fx_s, gen_s = synthetic(num_seeds=1)
    report.write_seed_results(tmp_path, NAMES, weights, obj_s, fx_s, gen_s)
    assert len(read_csv(tmp_path / "results_seeds.csv")) == 1 + 19
    assert "Over seeds" not in (tmp_path / "results.md").read_text()


def assert_png(path):
    data = path.read_bytes()
    assert data.startswith(b"\x89PNG\r\n\x1a\n")
    assert len(data) > 5_000


@pytest.mark.slow
def test_plot_figures_all(tmp_path):
    _, objectives, _, _ = synthetic()
    # "Ours": the paper's points moved, so both markers show.
    ours = objectives * np.array([5.0, 0.8, 0.9])
    _, obj_s, _, _ = synthetic(num_seeds=4)
    paths = figures.plot_figures(tmp_path, NAMES, ours, obj_s * np.array([5.0, 0.8, 0.9]))
    assert [p.name for p in paths] == ["fig2a.png", "fig2b.png", "fig2c.png", "fig3.png"]
    for p in paths:
        assert p.parent == tmp_path
        assert_png(p)


def _texts(fig):
    return [t.get_text().strip() for ax in fig.axes for t in ax.texts]


def test_figures_draw_our_points_and_the_papers():
    _, objectives, _, _ = synthetic()
    ours = objectives * np.array([5.0, 0.8, 0.9])
    figs = figures.figures(NAMES, ours)
    ax = figs["fig2c"].axes[0]  # velocity (y) vs WSM (x): T2, T3, T8-T11
    assert ax.get_xlabel().startswith("WSM") and ax.get_ylabel().startswith("velocity")
    # each T once as ours (bold) and once as the paper's (italic)
    labels = [t.get_text().strip() for t in ax.texts]
    for name in ("T2", "T3", "T8", "T9", "T10", "T11"):
        assert labels.count(name) == 2, (name, labels)
    points = np.concatenate([c.get_offsets() for c in ax.collections])
    i = NAMES.index("T2")
    paper_t2 = [r for r in TABLE if r.name == "T2"][0]
    # our T2 at (x = WSM, y = velocity), and the paper's
    assert np.any(np.all(np.isclose(points, [ours[i, 2], ours[i, 1]]), axis=1))
    assert np.any(np.all(np.isclose(points, [paper_t2.wsm, paper_t2.velocity]), axis=1))
    assert "T16" in _texts(figs["fig3"]) and "T2" not in _texts(figs["fig3"])


def test_convergence_figure_has_a_line_per_t():
    fig = figures.convergence_figure(history())
    best_ax, mean_ax = fig.axes[:2]
    lines = {ln.get_label(): ln for ln in best_ax.get_lines()}
    assert set(lines) == {row.name for row in TABLE}
    t1 = [row for row in TABLE if row.name == "T1"][0]
    np.testing.assert_allclose(lines["T1"].get_ydata(),
                               [t1.fx * (1 + 2.0 / (g + 1)) for g in range(6)], rtol=1e-6)
    assert best_ax.get_yscale() == "log" and "best" in best_ax.get_ylabel()


def test_plot_figures_subset(tmp_path):
    # fig2a shows T1, T2; fig2b T1; fig2c T2; fig3 neither.
    _, objectives, _, _ = synthetic()
    paths = figures.plot_figures(tmp_path, ["T1", "T2"], objectives[:2])
    assert [p.name for p in paths] == ["fig2a.png", "fig2b.png", "fig2c.png"]
    assert not (tmp_path / "fig3.png").exists()
    for p in paths:
        assert_png(p)
    only = figures.plot_figures(tmp_path / "b", ["T16", "mine"], objectives[:2])
    assert [p.name for p in only] == ["fig3.png"]
    assert figures.plot_figures(tmp_path / "c", ["mine"], objectives[:1]) == []


def test_plot_figures_skip_non_finite_points(tmp_path):
    _, objectives, _, _ = synthetic()
    objectives[1] = np.nan  # T2 fell
    objectives[15, 0] = np.inf
    assert len(figures.plot_figures(tmp_path, NAMES, objectives)) == 4


def history(num_generations=6, nan_mean=True):
    recs = []
    for g in range(num_generations):
        for i, row in enumerate(TABLE):
            recs.append(dict(generation=g, name=row.name, best_f=row.fx * (1 + 2.0 / (g + 1)),
                             mean_f=math.nan if nan_mean and (g + i) % 3 == 0 else
                             (math.inf if nan_mean and g == 2 else row.fx * 4 / (g + 1)),
                             vibration=row.vibration, velocity=row.velocity, wsm=row.wsm))
    return recs


def test_plot_convergence(tmp_path):
    path = figures.plot_convergence(tmp_path, history())
    assert path == tmp_path / "convergence.png"
    assert_png(path)


def test_plot_convergence_all_mean_nan_and_empty(tmp_path):
    recs = history(3)
    for r in recs:
        r["mean_f"] = math.nan
    assert_png(figures.plot_convergence(tmp_path, recs))
    assert figures.plot_convergence(tmp_path / "empty", []).exists()


def test_agreement_with_the_paper(tmp_path):
    weights, objectives, fx, genomes = synthetic()
    paper = np.array([row.objectives for row in TABLE])
    same = report.agreement(NAMES, paper)
    assert same["rows"] == 19
    assert all(same[k]["spearman"] == pytest.approx(1.0) for k in ("vibration", "velocity", "wsm"))
    scaled = report.agreement(NAMES, paper * np.array([5.0, 1.0, 0.5]))
    assert scaled["vibration"]["median_ratio"] == pytest.approx(5.0)
    assert scaled["wsm"]["median_ratio"] == pytest.approx(0.5)
    assert scaled["wsm"]["median_difference"] == pytest.approx(np.median(-0.5 * paper[:, 2]))
    flipped = report.agreement(NAMES, -paper)  # every order reversed, every sign flipped
    assert flipped["velocity"]["spearman"] == pytest.approx(-1.0)
    # no ratio across a sign change: none of the velocity rows keep their sign
    assert flipped["velocity"]["ratio_rows"] == 0 and np.isnan(flipped["velocity"]["median_ratio"])
    assert flipped["velocity"]["median_difference"] == pytest.approx(np.median(-2 * paper[:, 1]))
    mixed = paper.copy()
    mixed[:3, 2] *= -1  # three WSM rows change sign: the ratio is over the other 16
    m = report.agreement(NAMES, mixed)["wsm"]
    assert m["ratio_rows"] == int(np.sum(paper[3:, 2] != 0)) and m["median_ratio"] == 1.0
    assert report.spearman([1, 2, 2, 3], [10, 20, 20, 30]) == pytest.approx(1.0)  # ties
    assert np.isnan(report.spearman([1, 2], [1, 2]))
    report.write_results(tmp_path, NAMES, weights, paper, fx, genomes, PAPER_REFERENCE)
    md = (tmp_path / "results.md").read_text()
    assert "## Agreement with the paper" in md and "median ours - paper" in md
    assert "| velocity | 1.00 | +0 mm/s | 1.00 (n = 19) |" in md
