"""The accuracy–cost study: jobs, the dask sweep, failures, the report."""

import json
import math

import numpy as np
import pytest

from cosim.studies import accuracy_cost as study

TINY = {"still_water": ({"spacing": 0.1, "solver_tolerance": 1e-6, "pressure_source": "mixed",
                         "dt": 0.004},
                        {"spacing": ("spacing", (0.1, -1.0)),
                         "tolerance": ("solver_tolerance", (1e-3, 1e-6))})}


def test_jobs_share_the_base_run_and_name_unknown_problems():
    jobs = study.make_jobs()
    keys = [(j.problem, j.params) for j in jobs]
    assert len(keys) == len(set(keys))
    bases = [j for j in jobs if j.label() == "base"]
    assert sorted(j.problem for j in bases) == sorted(study.SWEEPS)
    for base in bases:
        assert {a for a, _ in base.axes} == set(study.SWEEPS[base.problem][1])
    spacing_levels = [j for j in jobs if j.problem == "dam_break"
                      and "spacing" in dict(j.axes)]
    assert len(spacing_levels) >= 3
    tolerances = [j for j in jobs if j.problem == "dam_break" and "tolerance" in dict(j.axes)]
    assert len(tolerances) >= 4
    substeps = {j.settings["substeps"] for j in jobs if j.problem == "block2d"}
    assert substeps == {1, 2, 4}
    with pytest.raises(ValueError, match="nope"):
        study.make_jobs(only=["nope"])


@pytest.fixture(scope="module")
def tiny_rows():
    from dask.distributed import Client, LocalCluster
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        return study.run_study(study.make_jobs(TINY), client=client, log=lambda line: None)


def test_a_failed_run_is_reported_and_the_rest_complete(tiny_rows):
    by_label = {r.job.label(): r for r in tiny_rows}
    assert set(by_label) == {"base", "spacing=-1.0", "solver_tolerance=0.001"}
    failed = by_label["spacing=-1.0"]
    assert failed.status == "failed" and "spacing" in failed.message
    for label in ("base", "solver_tolerance=0.001"):
        row = by_label[label]
        assert row.status == "ok"
        assert 0 < row.cost < 100 and row.particles > 0
        assert 0 <= row.error < 0.2 and "noise" in row.extra


def test_report_has_tables_recommendation_failures_plot_and_rows(tiny_rows, tmp_path):
    md, png, rows_json = study.write_report(tiny_rows, str(tmp_path / "ac.md"), "header")
    text = open(md, encoding="utf-8").read()
    assert "| tolerance | solver_tolerance=0.001 |" in text
    assert "## Cheapest settings of the sweep" in text and "error ≤ 5%" in text
    assert "## Failed runs" in text and "spacing=-1.0" in text
    import matplotlib.image
    pixels = matplotlib.image.imread(png)
    assert pixels.std() > 0.05
    rows = json.load(open(rows_json))["rows"]
    assert [r["status"] for r in rows].count("failed") == 1
    headers, again = study.load_rows(rows_json)
    assert headers == {"still_water": "header"}
    assert [(r.job, r.status) for r in again] == [(r.job, r.status) for r in tiny_rows]
    assert np.allclose([r.error for r in again], [r.error for r in tiny_rows], equal_nan=True)


def test_cheapest_picks_the_lowest_cost_within_the_target():
    job = study.Job("p", ())
    rows = [study.Row(job, "ok", error=0.04, cost=3.0), study.Row(job, "ok", error=0.02, cost=5.0),
            study.Row(job, "ok", error=0.005, cost=20.0), study.Row(job, "failed"),
            study.Row(job, "ok", error=0.2, cost=0.1)]
    assert study.cheapest(rows, 0.05).cost == 3.0
    assert study.cheapest(rows, 0.01).cost == 20.0
    assert study.cheapest(rows, 0.001) is None


def test_block_error_is_against_the_extrapolated_or_the_finest_run():
    def row(spacing, displacement, changed=()):
        job = study.Job("block2d", (("spacing", spacing),), changed)
        return study.Row(job, "ok", extra={"displacement (m)": displacement})
    # two levels: the finest is the reference
    rows = [row(0.1, 1.2, (("spacing", 0.1),)), row(0.05, 1.0),
            row(0.05, 0.9, (("substeps", 2),))]
    study.score_self_convergence(rows)
    assert rows[1].extra["reference"] and math.isnan(rows[1].error)
    assert np.allclose([rows[0].error, rows[2].error], [0.2, 0.1])
    # three levels converging at second order to 1.0: 1.4, 1.1, 1.025
    rows = [row(0.1, 1.4, (("spacing", 0.1),)), row(0.05, 1.1),
            row(0.025, 1.025, (("spacing", 0.025),))]
    study.score_self_convergence(rows)
    assert rows[0].extra["reference (m)"] == pytest.approx(1.0)
    assert np.allclose([r.error for r in rows], [0.4, 0.1, 0.025])


def test_command_line_rewrites_a_report_from_its_rows(tiny_rows, tmp_path, capsys):
    from cosim.cli import main
    _, _, rows_json = study.write_report(tiny_rows, str(tmp_path / "first.md"), "Measured here.")
    notes = tmp_path / "notes.md"
    notes.write_text("The base is cheapest.")
    out = tmp_path / "again"
    assert main(["study", "--from-rows", rows_json, "--notes", str(notes),
                 "--out", str(out)]) == 0
    text = (out / "accuracy_cost.md").read_text(encoding="utf-8")
    assert "Measured here." in text and "## Reading the results" in text
    assert "The base is cheapest." in text
    assert sorted(p.name for p in out.iterdir()) == sorted(study.REPORT_NAMES)
    assert main(["study", "--notes", str(tmp_path / "missing.md")]) == 2
    assert "missing.md: no such file" in capsys.readouterr().err
    assert main(["study", "--workers", "0"]) == 2


def test_a_problem_rerun_alone_replaces_its_rows_in_the_report(tiny_rows, tmp_path):
    from cosim.cli import main
    _, _, sweep = study.write_report(tiny_rows, str(tmp_path / "sweep.md"), "Measured there.")
    again = [study.Row(r.job, r.status, error=0.5, cost=r.cost) for r in tiny_rows[:1]]
    block = [study.Row(study.Job("block2d", (("spacing", 0.05),)), "ok", error=0.03, cost=9.0)]
    _, _, rerun = study.write_report(again + block, str(tmp_path / "rerun.md"), "Measured here.")
    headers, rows = study.merge_rows([study.load_rows(sweep), study.load_rows(rerun)])
    assert [(r.job.problem, r.error) for r in rows] == [("still_water", 0.5), ("block2d", 0.03)]
    assert study.header_text(headers) == "Measured here."  # every problem from the re-run
    headers, rows = study.merge_rows([({"block2d": "Measured here."}, block),
                                      study.load_rows(sweep)])
    assert [r.job.problem for r in rows] == ["block2d"] + ["still_water"] * len(tiny_rows)
    assert study.header_text(headers) == "block2d: Measured here. still_water: Measured there."
    # a merged report merged again keeps one header per problem, not the old line nested
    _, _, block_here = study.write_report(block, str(tmp_path / "block.md"), "Measured here.")
    mixed = tmp_path / "mixed"
    assert main(["study", "--from-rows", sweep, block_here, "--out", str(mixed)]) == 0
    _, _, later = study.write_report(block, str(tmp_path / "later.md"), "Measured later.")
    headers, _ = study.merge_rows([study.load_rows(str(mixed / "accuracy_cost.json")),
                                   study.load_rows(later)])
    assert study.header_text(headers) == "still_water: Measured there. block2d: Measured later."
    out = tmp_path / "merged"
    assert main(["study", "--from-rows", sweep, rerun, "--out", str(out)]) == 0
    text = (out / "accuracy_cost.md").read_text(encoding="utf-8")
    assert "## still_water" in text and "## block2d" in text and "Measured there." not in text
    assert main(["study", "--from-rows", sweep, str(tmp_path / "none.json")]) == 2


def test_a_study_never_writes_over_an_earlier_report(tiny_rows, tmp_path, capsys, monkeypatch):
    from cosim.cli import main
    _, _, rows_json = study.write_report(tiny_rows, str(tmp_path / "first.md"), "Measured here.")
    out = tmp_path / "report"
    assert main(["study", "--from-rows", rows_json, "--out", str(out)]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert main(["study", "--from-rows", rows_json, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "accuracy_cost.md exists" in err and "--overwrite" in err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert main(["study", "--from-rows", rows_json, "--out", str(out), "--overwrite"]) == 0
    monkeypatch.chdir(tmp_path)  # the default is a new folder in the working directory
    assert main(["study", "--from-rows", rows_json]) == 0
    made = [p for p in tmp_path.iterdir() if p.name.startswith("study-")]
    assert len(made) == 1 and (made[0] / "accuracy_cost.md").exists()


def test_rows_that_are_not_json_are_named(tmp_path, capsys):
    from cosim.cli import main
    bad = tmp_path / "rows.json"
    bad.write_text("{not json")
    assert main(["study", "--from-rows", str(bad), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert f"{bad}: not a study's rows (not JSON" in err and "Traceback" not in err
    bad.write_text('{"rows": [{"nothing": 1}]}')
    assert main(["study", "--from-rows", str(bad), "--out", str(tmp_path / "r")]) == 2
    assert "without the study's fields" in capsys.readouterr().err


def test_the_dam_break_error_is_the_validation_criterion():
    """The study's dam-break error is criterion 1 of the validation
    (tests/fluid/test_dam_break.py): Martin & Moyce with the release offset, so
    the accuracy–cost report and docs/results/validation.md read the same run
    the same way."""
    from cosim.studies.fluid_problems import run_dam_break
    row = study.PROBLEMS["dam_break"](resolution=8)
    assert row["error"] == pytest.approx(float(run_dam_break(resolution=8)["mm_offset_error"].max()),
                                         rel=1e-6)
    assert row["error"] != row["extra"]["vs M&M unshifted"]
