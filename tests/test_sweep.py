"""Gait atlas sweeps: grid and continuation tree, serial == Dask, resume, failures, warm starts."""

import json
import os
from pathlib import Path

import numpy as np
import pytest

from snakeplan.cli import main
from snakeplan.errors import InputError
from snakeplan.files import load_json
from snakeplan.solution import SCHEMA, Solution
from snakeplan.sweep import SweepGrid, load_sweep, parse_vary, read_table, run_sweep
from snakeplan.sweep.point import point_data
from snakeplan.verification import verify

#: The sweep of the tests: L/R of the variable inertia snakeboard (R = 1), purely kinematic
#: gaits moving along x, at N = 30 (at N = 20 the collocated kinematic gaits reach max |rho|
#: 1.8e-4 between the points and are, rightly, not verified against rho tolerance 1e-4).
PROBLEM = "vis-kinematic-x"
VARY = ["system.params.L=0.4:0.7:4"]
SETTINGS = {"transcription.intervals": 30}
#: Serial and Dask runs differ only in the BLAS threads of the solver (Dask workers run one),
#: so they agree to IPOPT's tolerance (tol = 1e-8), not bitwise.
SOLVER_TOL = 1e-6
#: In one process the same tasks repeat exactly (resume continues from the files: JSON floats
#: and .npz arrays round-trip exactly).
REPEAT_TOL = 1e-9


def _sweep(folder, **kw):
    return run_sweep(PROBLEM, VARY, folder, overrides=SETTINGS, **kw)


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    return _sweep(tmp_path_factory.mktemp("serial") / "sweep", workers=0)


# -- the grid -------------------------------------------------------------------------------


def test_vary_ranges_lists_and_errors():
    assert parse_vary("system.params.L=0.3:0.9:7").values == (0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9)
    assert parse_vary("objective.maximize=x,y,theta").values == ("x", "y", "theta")
    assert parse_vary("gait.steady=true,false").values == (True, False)
    assert parse_vary("gait.period=6.5").values == (6.5,)
    assert parse_vary("transcription.intervals=20:40:3").values == (20, 30, 40)  # integers stay integers
    assert all(isinstance(v, int) for v in parse_vary("transcription.intervals=20:40:3").values)
    for bad, reason in (("L", "expects KEY="), ("a.b=1:2", "START:STOP:COUNT"), ("a.b=1:2:x", "integer COUNT"),
                        ("a.b=1:2:0", "COUNT >= 1"), ("a.b=1,1", "repeated")):
        with pytest.raises(InputError, match=reason):
            parse_vary(bad)


def test_a_number_for_a_box_key_is_the_symmetric_box():
    data = point_data({"limits": {"alpha_dot": [-2.0, 2.0]}}, {"limits.alpha_dot": 1.5, "gait.period": 5.0}, "f")
    assert data["limits"]["alpha_dot"] == [-1.5, 1.5] and data["gait"]["period"] == 5.0
    with pytest.raises(InputError, match="unknown key 'limits.speed'.*alpha_dot"):
        point_data({}, {"limits.speed": 1.0}, "f")


@pytest.mark.parametrize("shape", [(1,), (4,), (7,), (4, 3), (3, 2, 5)])
def test_the_continuation_tree_reaches_every_point_from_a_neighbour(shape):
    axes = [parse_vary(f"k{i}.v=0:1:{n}") for i, n in enumerate(shape)]
    grid = SweepGrid(axes)
    seen = set()
    for index in grid.order():  # a serial order: every parent comes first
        par = grid.parent(index)
        if par is None:
            assert index == grid.centre
        else:
            assert par in seen
            assert sum(abs(a - b) for a, b in zip(index, par)) == 1  # a grid neighbour
            assert grid.depth(par) == grid.depth(index) - 1
            assert grid.neighbours(index)[0] == par
        seen.add(index)
    assert len(seen) == grid.size == int(np.prod(shape))
    assert len({grid.point_id(ix) for ix in seen}) == grid.size
    # the longest chain: both halves of every axis walked from the centre
    assert grid.critical_path() == 1 + sum(max(c, n - 1 - c) for c, n in zip(grid.centre, shape))


def test_a_line_of_sixteen_runs_as_two_branches():
    grid = SweepGrid([parse_vary("a.b=0:1:16")])
    assert grid.centre == (7,)
    assert grid.critical_path() == 9  # so 2 workers can be at most 16 / 9 = 1.78 times faster


# -- running sweeps ---------------------------------------------------------------------------


def test_every_point_is_solved_verified_and_written(serial):
    rows = serial.rows
    assert [r["point"] for r in rows] == ["p0000", "p0001", "p0002", "p0003"]
    assert [r["system.params.L"] for r in rows] == [0.4, 0.5, 0.6, 0.7]
    assert all(r["status"] == "solved" and r["verified"] and r["family"] == "kinematic" for r in rows)
    assert all(r["motion"] > 0.1 for r in rows)  # m per cycle along +x
    # continuation: the centre (L = 0.5) cold, each other point from its neighbour toward it
    starts = {r["point"]: r["start"] for r in rows}
    assert starts == {"p0001": "cold start", "p0000": "warm start from p0001", "p0002": "warm start from p0001",
                      "p0003": "warm start from p0002"}
    for r in rows:
        path = serial.directory / r["file"]
        sol = Solution.load(path)
        assert sol.system.params["L"] == r["system.params.L"]
        assert sol.problem.intervals == 30
        assert abs(sol.displacement.x - r["x"]) <= REPEAT_TOL
        assert verify(path).verified
        assert load_json(path, SCHEMA)["sweep"]["values"] == {"system.params.L": r["system.params.L"]}
    # the CSV holds the same rows
    table = read_table(serial.table)
    for a, b in zip(table, rows):
        assert a["point"] == b["point"] and a["status"] == b["status"] and a["iterations"] == b["iterations"]
        assert abs(a["motion"] - b["motion"]) <= 1e-12


@pytest.mark.slow
def test_a_local_dask_cluster_gives_the_serial_results(serial, tmp_path, capsys):
    import dask

    folder = tmp_path / "sweep"
    with dask.config.set({"temporary-directory": str(tmp_path / "dask")}):  # worker scratch space
        code = main(["sweep", PROBLEM, "--vary", VARY[0], "--intervals", "30", "--workers", "2", "-o", str(folder)])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert "on 2 Dask worker(s): 4 solved, 0 unverified, 0 failed" in out
    assert sum(line.startswith("[") for line in err.splitlines()) == 4  # one progress line per point
    assert "| 0 failed |" in err.splitlines()[-1]
    manifest, rows = load_sweep(folder)
    for a, b in zip(rows, serial.rows):
        assert (a["point"], a["status"], a["family"], a["start"]) == (b["point"], b["status"], b["family"], b["start"])
        for k in ("motion", "x", "y", "theta", "I_geo_x", "rho_max"):
            assert abs(a[k] - b[k]) <= SOLVER_TOL, (a["point"], k)
    assert (folder / "sweep.png").exists()


@pytest.mark.slow
def test_an_existing_dask_scheduler_is_used(tmp_path):
    from dask.distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None,
                      local_directory=str(tmp_path / "dask"), silence_logs=40) as cluster:
        res = run_sweep(PROBLEM, ["system.params.L=0.5"], tmp_path / "one", overrides=SETTINGS, verify=False,
                        scheduler=cluster.scheduler_address)
        assert len(cluster.scheduler.workers) == 1  # our cluster is still up: the sweep did not close it
    assert res.workers == 1 and res.rows[0]["status"] == "solved" and res.rows[0]["verified"] is None


def _boom(x):
    raise RuntimeError(f"worker lost at {x}")


def _echo(x):
    return {"got": x}


def test_a_job_whose_parent_crashed_still_runs_cold(tmp_path):
    from dask.distributed import Client, LocalCluster

    from snakeplan.sweep.executor import DaskExecutor

    with LocalCluster(n_workers=1, processes=False, dashboard_address=None, silence_logs=40) as cluster, \
            Client(cluster) as client:
        ex = DaskExecutor(1, None, client)
        out = dict(ex.run([("a", _boom, [1]), ("b", _echo, [("result-of", "a")]), ("c", _echo, [("result-of", "b")]),
                           ("d", _echo, [2])]))
        ex.close()  # a client it did not make stays open
        assert client.status == "running"
    assert "RuntimeError: worker lost at 1" in out["a"]["error"]
    assert out["b"] == {"got": None}  # continued cold, not failed with its parent
    assert out["c"] == {"got": {"got": None}} and out["d"] == {"got": 2}


def _add(x, parent):
    return {"sum": x + (parent["sum"] if parent else 0)}


def test_serial_and_dask_executors_run_one_loop_to_the_same_results():
    """One loop over futures for both backends: the same tree gives the same results; the
    serial one runs the jobs in the order given and lets an exception through."""
    from dask.distributed import Client, LocalCluster

    from snakeplan.sweep.executor import DaskExecutor, SerialExecutor, make_executor

    jobs = [("a", _add, [1, None]), ("b", _add, [2, ("result-of", "a")]), ("c", _add, [3, ("result-of", "b")]),
            ("d", _add, [4, None]), ("e", _add, [5, ("result-of", "a")])]
    serial = make_executor(0)
    assert isinstance(serial, SerialExecutor) and serial.workers == 0
    order = list(serial.run(jobs))
    assert [pid for pid, _ in order] == ["a", "b", "c", "d", "e"]
    want = {"a": 1, "b": 3, "c": 6, "d": 4, "e": 6}
    assert {pid: r["sum"] for pid, r in order} == want
    with LocalCluster(n_workers=1, processes=False, dashboard_address=None, silence_logs=40) as cluster, \
            Client(cluster) as client:
        ex = DaskExecutor(1, None, client)
        assert {pid: r["sum"] for pid, r in ex.run(jobs)} == want
        ex.close()
    with pytest.raises(RuntimeError, match="worker lost at 7"):
        list(make_executor(0).run([("a", _boom, [7]), ("b", _echo, [("result-of", "a")])]))


@pytest.mark.slow
def test_an_interrupted_sweep_resumes_without_resolving(serial, tmp_path):
    folder = tmp_path / "sweep"
    seen = []

    def stop_after_two(ev):
        seen.append(ev.row["point"])
        if len(seen) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        _sweep(folder, workers=0, progress=stop_after_two)
    table = {r["point"]: r["status"] for r in read_table(folder / "sweep.csv")}
    assert table == {"p0000": "solved", "p0001": "solved", "p0002": "pending", "p0003": "pending"}  # none dropped
    stamps = {p: os.stat(folder / "points" / f"{p}.json").st_mtime_ns for p in ("p0000", "p0001")}

    res = _sweep(folder, workers=0)
    assert sorted(res.skipped) == ["p0000", "p0001"] and sorted(res.solved) == ["p0002", "p0003"]
    assert {p: os.stat(folder / "points" / f"{p}.json").st_mtime_ns for p in stamps} == stamps
    for a, b in zip(res.rows, serial.rows):  # the resumed points continue from the files exactly
        assert a["start"] == b["start"] and a["iterations"] == b["iterations"]
        assert abs(a["motion"] - b["motion"]) <= REPEAT_TOL
    # a third run has nothing to do
    again = _sweep(folder, workers=0)
    assert again.solved == [] and len(again.skipped) == 4


@pytest.mark.slow
def test_warm_starts_take_fewer_iterations_than_cold_starts(serial, tmp_path):
    cold = _sweep(tmp_path / "cold", workers=0, continuation=False, verify=False)
    assert all(r["start"] == "cold start" for r in cold.rows)
    assert all(r["status"] == "solved" for r in cold.rows)
    # the centre point starts cold in both; measured on the other three: 80 against 178
    warm_it = sum(r["iterations"] for r in serial.rows if r["point"] != "p0001")
    cold_it = sum(r["iterations"] for r in cold.rows if r["point"] != "p0001")
    assert warm_it < 0.75 * cold_it, (warm_it, cold_it)
    assert serial.iterations < cold.iterations


@pytest.mark.slow
def test_an_infeasible_point_is_recorded_failed_with_its_status(tmp_path, capsys):
    # a keep-out of 2.5 rad around the singular configurations leaves no room in the joint box
    folder = tmp_path / "margin"
    code = main(["sweep", "vis-kinodynamic-x", "--vary", "limits.singularity_margin=0.2,2.5", "--intervals", "30",
                 "--set", "objective.effort=0.2",
                 "--workers", "0", "-o", str(folder), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 3
    assert len(err) == 1 and "p0001" in err[0] and "recorded as failed" in err[0]
    manifest, rows = load_sweep(folder)
    ok, bad = rows
    assert ok["status"] == "solved" and ok["family"] == "kinodynamic"
    assert bad["status"] == "failed" and bad["return_status"] == "Infeasible_Problem_Detected"
    assert "most violated" in bad["message"] and "singularity margin" in bad["message"], bad["message"]
    assert bad["family"] is None and bad["motion"] is None  # a failed iterate is not reported as a gait
    assert bad["attempts"] >= 2  # warm from its neighbour, then a fresh multi-start
    data = load_json(folder / bad["file"], SCHEMA)  # the last iterate is still written, marked failed
    assert data["status"]["success"] is False
    assert not verify(folder / bad["file"]).converged
    assert (folder / "sweep.png").stat().st_size > 10_000


def test_the_sweep_picture_marks_families_and_failures(serial, tmp_path):
    from snakeplan import plot

    manifest, rows = load_sweep(serial.directory)
    fig = plot.sweep(manifest, rows)
    gids = [ln.get_gid() for ln in fig.axes[0].get_lines() if ln.get_gid()]
    assert sorted(gids) == sorted(f"point:{r['point']}:kinematic" for r in rows)
    ys = {ln.get_gid(): ln.get_ydata()[0] for ln in fig.axes[0].get_lines() if ln.get_gid()}
    assert all(abs(ys[f"point:{r['point']}:kinematic"] - r["motion"]) <= 1e-12 for r in rows)
    assert fig.axes[0].get_ylabel() == "net x per cycle (m)"
    rows[2] = {**rows[2], "status": "failed", "motion": None, "family": None}
    gids = [ln.get_gid() for ln in plot.sweep(manifest, rows).axes[0].get_lines()]
    assert "failed" in gids and "point:p0002:kinematic" not in gids
    # two axes: a heat map with one marker per point
    grid_manifest = {"axes": [{"key": "a.b", "values": [1, 2]}, {"key": "c.d", "values": ["x", "y", "theta"]}],
                     "motion": "m", "problem": {"name": "t"}}
    grid_rows = [{"point": f"p{k:04d}", "status": "failed" if k == 4 else "solved", "family": "dynamic",
                  "motion": float(k)} for k in range(6)]
    fig = plot.sweep(grid_manifest, grid_rows)
    gids = [ln.get_gid() for ln in fig.axes[0].get_lines()]
    assert gids.count("failed") == 1 and sum(g.startswith("point:") for g in gids) == 5
    # the heat map's cell (column i of a.b, row j of c.d) holds point k = 3 i + j (C order)
    cells = np.ma.getdata(fig.axes[0].collections[0].get_array()).reshape(3, 2)
    mask = np.ma.getmaskarray(fig.axes[0].collections[0].get_array()).reshape(3, 2)
    for k in range(6):
        i, j = divmod(k, 3)
        assert mask[j, i] if k == 4 else cells[j, i] == float(k)


def test_bad_sweeps_fail_before_any_work_and_lose_nothing(serial, tmp_path, capsys):
    cases = [
        (["--vary", "system.params.Q=1,2"], "unknown parameter|Q"),
        (["--vary", "limits.speed=1,2"], "unknown key 'limits.speed'"),
        (["--vary", "system.params.L=-1,0.5"], "sweep point p0000"),
        (["--vary", "gait.family=kinematic,walking"], "walking"),
        ([], "--vary"),
    ]
    for extra, pattern in cases:
        folder = tmp_path / "bad"
        code = main(["sweep", PROBLEM, *extra, "-o", str(folder), "--workers", "0"])
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1 and err[0].startswith("snakeplan: error:"), (extra, err)
        assert __import__("re").search(pattern, err[0]), (pattern, err[0])
        assert not folder.exists()
    # a folder of another sweep is refused and left as it was
    before = {p.name: p.stat().st_mtime_ns for p in (serial.directory / "points").iterdir()}
    code = main(["sweep", PROBLEM, "--vary", "system.params.L=0.4,0.5", "-o", str(serial.directory), "--workers", "0"])
    assert code == 2 and "holds a different sweep" in capsys.readouterr().err
    assert {p.name: p.stat().st_mtime_ns for p in (serial.directory / "points").iterdir()} == before
    code = main(["sweep", "vis-plan-mixed", "--vary", "system.params.L=0.4,0.5", "-o", str(tmp_path / "p")])
    assert code == 2 and "planning problem" in capsys.readouterr().err
    manifest = json.loads((serial.directory / "sweep.json").read_text())
    assert manifest["axes"] == [{"key": "system.params.L", "values": [0.4, 0.5, 0.6, 0.7]}]


def test_the_parquet_table_holds_the_csv_rows(serial):
    pq = pytest.importorskip("pyarrow.parquet")
    table = pq.read_table(serial.directory / "sweep.parquet").to_pylist()
    csv_rows = read_table(serial.table)
    assert [r["point"] for r in table] == [r["point"] for r in csv_rows]
    for a, b in zip(table, csv_rows):
        assert a["system.params.L"] == b["system.params.L"] and a["status"] == b["status"]
        assert a["iterations"] == b["iterations"] and abs(a["motion"] - b["motion"]) <= 1e-12


def test_a_point_without_a_writable_iterate_is_recorded_and_the_sweep_goes_on(tmp_path, capsys):
    # rho0 = 1e300 makes IPOPT's iterates diverge to non-finite values: no solution file can be
    # written for the point, so it is recorded as failed and the sweep goes on
    folder = tmp_path / "nan"
    code = main(["sweep", "vis-kinodynamic-x", "--vary", "gait.rho0=1e300,0", "--intervals", "16",
                 "--workers", "0", "--no-verify", "--no-retry", "-o", str(folder), "--quiet"])
    assert code == 3 and "recorded as failed" in capsys.readouterr().err
    bad, ok = read_table(folder / "sweep.csv")
    assert bad["status"] == "failed" and bad["return_status"] == "Diverging_Iterates"
    assert ok["status"] == "solved" and ok["verified"] is None  # --no-verify
    record = json.loads((folder / "points" / "p0000.failed.json").read_text())
    assert record["schema"] == "snakeplan.sweep-point/1"
    assert record["sweep"]["attempts"][0]["return_status"] == "Diverging_Iterates"
    assert not (folder / "points" / "p0000.json").exists()


def test_crashed_points_are_solved_again_and_the_identity_ignores_the_path(serial, tmp_path):
    from snakeplan.problems import load_problem_data
    from snakeplan.sweep.run import _crashed
    from snakeplan.sweep.store import CRASHED, SweepFolder

    folder = SweepFolder(tmp_path / "f")
    folder.points.mkdir(parents=True)
    task = {"id": "p0000", "index": (0,), "values": {"a.b": 1}, "sha256": "abc"}
    folder.write(task, _crashed(task, "worker lost"))
    assert (folder.points / "p0000.failed.json").exists()
    assert folder.finished("p0000", "abc") is None  # a lost worker is not the point's result
    assert _crashed(task, "x")["return_status"] == CRASHED
    # the shipped problem named by its file's absolute path is the same sweep: nothing to solve
    _, source, _ = load_problem_data(PROBLEM)
    again = run_sweep(str(Path(source).resolve()), VARY, serial.directory, overrides=SETTINGS, workers=0)
    assert again.solved == [] and len(again.skipped) == 4


def test_unusable_folders_and_schedulers_are_one_line_errors(tmp_path, capsys):
    afile = tmp_path / "a-file"
    afile.write_text("x")
    for extra in (["-o", str(afile)], ["-o", str(tmp_path / "out"), "--scheduler", "bogus"]):
        code = main(["sweep", PROBLEM, "--vary", "system.params.L=0.5", *extra, "--quiet"])
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1 and err[0].startswith("snakeplan: error:"), err
    assert afile.read_text() == "x"
