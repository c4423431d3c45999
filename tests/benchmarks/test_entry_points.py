"""Every entry point of ``benchmarks/`` runs as a user runs it (``python -m benchmarks ...`` in a
subprocess): its ``--help``, and each command in its smallest mode, writing its CSV or JSON with a
provenance sidecar that holds the command, commit, threads, machine speed, versions, start and wall
time.  Commands of minutes are marked ``slow``; those of hours (``bie accuracy-vs-cost``,
``migration``, ``collision``, ``resolution``) are run by ``--help`` only (the first by the workflow's
rule).  The committed data's sidecars are checked by ``tools check-sidecars``."""
import csv
import datetime
import hashlib
import json
import math
import re
import shutil

import numpy as np
import pytest

from bie.scenes.driver import Output, run
from bie.scenes.suspension import SuspensionConfig
from margio.files import source_commit
from tests._bench import ROOT, run_benchmark, sidecar

#: what every run entry of a sidecar written by a command holds
PROVENANCE = {"command", "argv", "cwd", "commit", "dirty", "started", "wall_s", "status", "threads",
              "machine", "versions"}
B_RUN = ROOT / "data" / "suspension" / "phi12_xf0.5_n24_nsub2_r0.25_strat_s2"
B_RUNS = [B_RUN, ROOT / "data" / "suspension" / "phi12_xf0.5_n24_nsub2_r0.25_strat_s3"]
#: a committed run that ended on a fold in contact
FOLD_RUN = ROOT / "data" / "suspension" / "phi12_xf0.5_n24_nsub2_r0.25_rand_s3"
HOURS = {("bie", "accuracy-vs-cost"), ("bie", "migration"), ("bie", "collision"), ("bie", "resolution")}


def check_sidecar(path, words, speed=False, runs=1):
    """The sidecar of ``path`` describes it, and its last run is this command's, finished."""
    side = sidecar(path)
    assert side["format"] == 1 and side["file"] == path.name
    assert side["sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
    if path.suffix == ".csv":
        with open(path, newline="") as fh:
            table = list(csv.reader(fh))
        assert side["rows"] == len(table) - 1 and side["columns"] == table[0]
    assert len(side["runs"]) == runs, side["runs"]
    run = side["runs"][-1]
    assert PROVENANCE <= set(run), PROVENANCE - set(run)
    assert run["status"] == "finished" and words in run["command"]
    assert side["regenerate"][-1] == run["command"]          # the command that makes it again
    assert run["command"].startswith("NUMBA_NUM_THREADS=1 python -m benchmarks ")
    assert run["argv"][:3] == ["python", "-m", "benchmarks"]
    # the tree may change while a command runs: its commit, not its dirty flag, is compared
    assert run["commit"] == source_commit().removesuffix("+dirty") and isinstance(run["dirty"], bool)
    assert run["threads"]["numba"] == 1 and run["threads"]["NUMBA_NUM_THREADS"] == "1"
    assert "OMP_NUM_THREADS" in run["threads"] and run["threads"]["cpus"] >= 1
    assert set(run["versions"]) == {"python", "numpy", "scipy", "numba"}
    assert datetime.datetime.fromisoformat(run["started"]).tzinfo is not None
    assert run["wall_s"] > 0
    speeds = run["machine"]["speed_ms"]
    if speed:
        assert speeds["start"]["1"] > 0 and speeds["end"]["1"] > 0 and "3888" in speeds["kernel"]
        assert len(run["machine"]["load_average"]["end"]) == 3
    else:
        assert speeds.startswith("not measured")
    return side


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Two short suspension runs of one start (dt factor 0.5 and 0.25)."""
    tmp = tmp_path_factory.mktemp("runs")
    for name, f in (("a", 0.5), ("b", 0.25)):
        run(SuspensionConfig(ca=(0.2, 0.5), xf=0.5, phi=0.05, n=2, strain=0.3, nsub=1, seed=1,
                             record=0.05, checkpoint_every=0.1, dt_factor=f),
            Output(folder=tmp / name))
    return tmp


# --- --help ----------------------------------------------------------------------------------------

@pytest.mark.parametrize("domain", [None, "bie", "slit", "suspension", "hmc", "tools"])
def test_help(tmp_path, domain):
    r = run_benchmark(*([domain] if domain else []), "--help", cwd=tmp_path)
    assert r.stdout.startswith("usage: python -m benchmarks")


def test_one_help_lists_every_command_and_help_all_explains_each(tmp_path):
    index = run_benchmark("--help", cwd=tmp_path).stdout.split("commands:")[1]
    commands = re.findall(r"^    (bie|slit|suspension|hmc|tools) ([a-z-]+)", index, re.M)
    assert len(commands) == 45 and len(set(commands)) == 45
    full = run_benchmark("--help-all", cwd=tmp_path).stdout
    for domain, name in commands:
        assert f"usage: python -m benchmarks {domain} {name} " in full, (domain, name)


# --- each command in its smallest mode -------------------------------------------------------------

#: (arguments, outputs with a sidecar, True: time the machine); paths relative to the run's folder
SMALL = {
    "bie shear-convergence": (["--ca", "0.5", "--nsub", "1", "--strain", "0.2", "--out", "sc.csv"],
                              ["sc.csv"], True),
    "bie dt-sweep": (["--nsub", "1", "--ca", "0.5", "--strain", "0.1", "--iters", "1", "--out", "dt.csv"],
                     ["dt.csv"], False),
    "bie rigid": (["--nsub", "1", "--deltas", "1.0", "--ca", "0.5", "--out-dir", ".", "--out", "rigid.csv"],
                  ["rigid.csv"], False),
    "bie rigid-summary": (["--rows", ROOT / "data/benchmarks/rigid_pair.csv", "--out-dir", ".",
                           "--no-figure"], ["rigid_pair_summary.csv"], False),
    "bie collide-dt": (["--pairs", "0.5:0.5:1.0", "--variants", "rk2:1.0", "--nsub", "1", "--out",
                        "cdt.csv"], ["cdt.csv"], False),
    "bie repulsion": (["--nsub", "1", "--out", "rep.csv"], ["rep.csv"], False),
    "slit table-speed": (["--y0", "2", "--degree", "5", "--reps", "2"],
                         ["results/benchmarks/slit_table_speed.csv"], False),
    "suspension speed": (["--n", "2", "--nsub", "1", "--dt-factor", "1.0", "--strain", "0.05", "--out",
                          "ss.csv"], ["ss.csv"], False),
    "suspension start-volume": (["--n", "2", "--nsub", "1", "--strain", "0.05", "--variants", "rk2:1.0",
                                 "--ramp", "0", "--out", "sv.csv"], ["sv.csv"], False),
    "suspension physics": ([B_RUN, "--out", "phys"], [f"phys/{B_RUN.name}.json"], False),
    "hmc master-stability": (["--cells", "64", "--out", "ms.csv"], ["ms.csv"], False),
    "hmc transient-fit": (["--runs", *B_RUNS, "--tables", ROOT / "tests/hmc/data/fast_preset_tables",
                           "--n0", "0.1", "--xi", "0.5", "--cells", "32", "--out", "tf.csv"],
                          ["tf.csv"], False),
    "hmc sensitivity": (["--tables", ROOT / "tests/hmc/data/fast_preset_tables",
                         "--pure", ROOT / "data/suspension/stats/phi12_xf0.json",
                         "--mixture", ROOT / "data/suspension/stats/phi12_xf0.5.json", "--cells", "32",
                         "--paper-xi", "0.63", "--inputs", "Delta_ff", "delta_cut", "--out", "sens.csv"],
                        ["sens.csv"], False),
    "suspension starts": (["--start", "a", B_RUNS[0], "--start", "b", B_RUNS[1], "--out", "st.csv"],
                          ["st.csv"], False),
    "suspension seed-errors": (["--point", "x:200", *B_RUNS, "--out", "se.csv"], ["se.csv"], False),
    "suspension walls": ([B_RUN, "--window", "100", "--out", "walls.csv"], ["walls.csv"], False),
    "suspension folds": ([FOLD_RUN, B_RUN, "--out", "folds.csv"], ["folds.csv"], False),
    "suspension finite-size": (["--size", "24", *B_RUNS, "--until", "200", "--out", "fs.csv"], ["fs.csv"],
                               False),
}


@pytest.mark.parametrize("command", list(SMALL))
def test_a_command_writes_its_results_with_their_provenance(tmp_path, command):
    args, outputs, speed = SMALL[command]
    run_benchmark(*command.split(), *args, cwd=tmp_path, machine_speed=speed)
    for out in outputs:
        check_sidecar(tmp_path / out, command, speed)


def test_the_sensitivity_moves_one_input_at_a_time(tmp_path):
    """Two inputs, each at 1 ± 0.05: four rows, each with the base calibration beside it; a change
    of δ_cut moves ξ, so its dξ/dε is finite and the same on both of its rows."""
    args, _, _ = SMALL["hmc sensitivity"]
    run_benchmark("hmc", "sensitivity", *args, cwd=tmp_path)
    rows = list(csv.DictReader(open(tmp_path / "sens.csv")))
    assert [(r["input"], float(r["eps"])) for r in rows] == [
        ("Delta_ff", -0.05), ("Delta_ff", 0.05), ("delta_cut", -0.05), ("delta_cut", 0.05)]
    assert len({(r["n0_base"], r["xi_base"]) for r in rows}) == 1
    cut = [r for r in rows if r["input"] == "delta_cut"]
    assert cut[0]["dxi_deps"] == cut[1]["dxi_deps"] and float(cut[0]["xi"]) != float(cut[1]["xi"])


def test_the_finite_size_table_gives_each_n_its_seeds_statistics(tmp_path):
    """A row per N and species with the seeds' combined d-hat (as ``bi-stats`` gives it) and the
    box of that N; a run whose capsules are not the N it is listed under is refused."""
    from hmc import suspension_runs as sruns
    from margio.tables import slit_width

    args, _, _ = SMALL["suspension finite-size"]
    run_benchmark("suspension", "finite-size", *args, cwd=tmp_path)
    rows = list(csv.DictReader(open(tmp_path / "fs.csv")))
    st = sruns.suspension_statistics(B_RUNS, slit_width(0.197), until=200)
    assert [(r["n"], r["species"]) for r in rows] == [("24", "s"), ("24", "f")]
    for r in rows:
        assert float(r["dhat"]) == pytest.approx(st["dhat"][r["species"]], rel=1e-12)
        assert float(r["dhat_err"]) == pytest.approx(st["dhat_err"][r["species"]], rel=1e-12)
        # 24 unit spheres at phi_v 0.12 in H = 2/0.197: Lx Lz H phi = 24 (4 pi / 3)
        assert float(r["lx"]) * float(r["lz"]) * float(r["H"]) * 0.12 == pytest.approx(24 * 4 * math.pi / 3)
        assert 0 < float(r["wall_gap_min"]) < float(r["wall_gap_q"]) < float(r["H"]) / 2
        # the relaxation time averages the resolved fits only
        taus = [float(x) for x in r["tau_relax_runs"].split()]
        ok = [x == "True" for x in r["relax_resolved_runs"].split()]
        assert len(ok) == len(taus) and r["relax_resolved"] == str(all(ok))
        good = [x for x, k in zip(taus, ok) if k]
        assert (float(r["tau_relax"]) == pytest.approx(sum(good) / len(good), abs=0.06)) if good else r["tau_relax"] == ""
    assert (tmp_path / "fs.png").stat().st_size > 10_000
    bad = run_benchmark("suspension", "finite-size", "--size", "48", B_RUN, "--out", "bad.csv", cwd=tmp_path,
                        expect=None)
    assert bad.returncode != 0 and "has 24 capsules, not 48" in bad.stderr


def test_a_fold_is_placed_at_its_last_record(tmp_path):
    """The folds table's row of a committed fold: the capsule and neighbour its failure line
    names, r and D read from the series at the last record before the fold; a run that did not
    fold adds its strain only, and runs none of which folded are refused."""
    from margio import runfolder

    args, _, _ = SMALL["suspension folds"]
    run_benchmark("suspension", "folds", *args, cwd=tmp_path)
    (row,) = list(csv.DictReader((tmp_path / "folds.csv").open()))
    summary = runfolder.read_summary(FOLD_RUN)
    event = runfolder.fold_event(summary)
    rec = runfolder.read_records(FOLD_RUN / "series.csv")
    k = max(i for i, t in enumerate(rec[:, 0, 0]) if t <= event["strain"])
    H, i = summary["box"][1], event["capsule"]
    assert row["run"] == FOLD_RUN.name and int(row["capsule"]) == i and int(row["neighbour"]) == event["neighbour"]
    assert float(row["record_strain"]) == rec[k, 0, 0] < event["strain"] < rec[k, 0, 0] + 1.0
    assert float(row["r"]) == pytest.approx(abs(rec[k, i, 4] - H / 2) / (H / 2))
    assert float(row["D"]) == pytest.approx(rec[k, i, 6]) and float(row["ca"]) == summary["ca"][int(rec[0, i, 2])]
    assert 0.0 <= float(row["r_percentile"]) <= 1.0
    # the folds, strain and floppy capsule-strain of each start: the fold's run and the one without
    per = {(g["start"], g["n"]): g for g in sidecar(tmp_path / "folds.csv")["runs"][-1]["details"]["per_start"]}
    span = rec[-1, 0, 0] - rec[0, 0, 0]
    assert per[("random", 24)] == {"start": "random", "n": 24, "folds": 1, "strain": span,
                                   "floppy_capsule_strain": span * (rec[0, :, 2] == 1).sum()}
    assert per[("stratified", 24)]["folds"] == 0 and per[("stratified", 24)]["strain"] == 300.0
    bad = run_benchmark("suspension", "folds", B_RUN, "--out", "none.csv", cwd=tmp_path, expect=None)
    assert bad.returncode != 0 and "none of the runs ended on a fold" in bad.stderr


def test_each_walls_layer_is_its_halfs_capsules(tmp_path):
    """The walls table of a committed run: each window's d-hat of a species at a wall is the
    mean over the records of that half's capsules of the species (computed here from the
    series), c their difference; the sidecar has each run's correlation times and the walls'
    correlation."""
    from margio import runfolder

    args, _, _ = SMALL["suspension walls"]
    run_benchmark("suspension", "walls", *args, cwd=tmp_path)
    rows = list(csv.DictReader((tmp_path / "walls.csv").open()))
    t, y, sp = runfolder.read_series(B_RUN / "series.csv")
    H = runfolder.read_summary(B_RUN)["box"][1]
    assert [float(r["strain_lo"]) for r in rows] == [0.0, 100.0, 200.0]
    m = (t >= 100) & (t < 200)
    upper_f = [np.abs(yk[(yk >= H / 2) & (sp == 1)] - H / 2).mean() * 2 / H for yk in y[m]]
    assert float(rows[1]["upper_f"]) == pytest.approx(np.mean(upper_f))
    assert float(rows[1]["upper_c"]) == pytest.approx(float(rows[1]["upper_s"]) - float(rows[1]["upper_f"]))
    assert float(rows[1]["lower_n_s"]) + float(rows[1]["upper_n_s"]) == pytest.approx((sp == 0).sum())
    stats = sidecar(tmp_path / "walls.csv")["runs"][-1]["details"]["per_run"][B_RUN.name]
    assert -1.0 <= stats["walls_correlation"] <= 1.0 and stats["tau_lower"] > 0 and stats["strain"] == 300.0


def test_the_starts_are_compared_window_by_window(tmp_path):
    args, _, _ = SMALL["suspension starts"]
    run_benchmark("suspension", "starts", *args, "--window", "50", "--until", "200", cwd=tmp_path)
    rows = list(csv.DictReader(open(tmp_path / "st.csv")))
    assert [float(r["strain_hi"]) for r in rows] == [50.0, 100.0, 150.0, 200.0]
    for r in rows:
        for k in "sf":
            assert float(r[f"spread_{k}"]) == pytest.approx(abs(float(r[f"a_{k}"]) - float(r[f"b_{k}"])))
    assert (tmp_path / "st.png").stat().st_size > 10_000
    side = json.loads((tmp_path / "st.csv.json").read_text())
    details = side["runs"][-1]["details"]
    assert set(details["spread_decay"]) == {"s", "f"} and details["fit_from"] == 100.0


def test_a_command_that_prints_says_its_provenance_in_its_log(tmp_path):
    r = run_benchmark("bie", "speed", "--nsub", "1", "--repeat", "2", cwd=tmp_path)
    assert "membrane forces nsub=1" in r.stdout
    assert re.search(r"^# benchmark running: commit \S+, numba threads 1", r.stderr, re.M)
    assert re.search(r"^# benchmark finished: .*wall [0-9.]+ s$", r.stderr, re.M)
    r = run_benchmark("hmc", "agreement", "--np", "20", "--xf", "0.5", "--cases", "A", "--strain",
                      "1000", "--threads", "1", cwd=tmp_path)
    assert "z " in r.stdout.splitlines()[0]
    r = run_benchmark("tools", "machine-speed", cwd=tmp_path)
    assert "all-pairs point forces of 3888 nodes, 1 thread(s)" in r.stdout


def test_appended_rows_keep_the_earlier_runs_in_the_sidecar(tmp_path):
    """bending appends a row a run (a rerun skips those there): the sidecar keeps both commands."""
    base = ["bie", "bending", "--ca", "0.5", "--nsub", "1", "--strain", "0.5", "--settle", "0",
            "--out", "bend.csv", "--bending"]
    run_benchmark(*base, "0", cwd=tmp_path)
    r = run_benchmark(*base, "0", "1e-3", cwd=tmp_path)
    assert "skip Ca 0.5 nsub 1 E_b 0.0" in r.stdout
    side = check_sidecar(tmp_path / "bend.csv", "bie bending", runs=2)
    assert side["rows"] == 2 and side["runs"][0]["command"].endswith("--bending 0")


def test_rows_with_new_columns_do_not_stand_shifted(tmp_path):
    """slit migration appends the slit-only rows' columns, then rows with the one-wall columns: the
    file is made again with both, the earlier row's new cells empty."""
    args = ["slit", "migration", "--ca", "0.5", "--y0", "2", "--nsub", "1"]
    run_benchmark(*args, "--no-wall", cwd=tmp_path)
    run_benchmark(*args, cwd=tmp_path)
    out = tmp_path / "results/benchmarks/slit_migration.csv"
    rows = list(csv.DictReader(out.open()))
    assert [r["vw_y0"] == "" for r in rows] == [True, False]
    assert rows[0]["vm_slit"] == rows[1]["vm_slit"] and float(rows[1]["correction"]) > 0
    check_sidecar(out, "slit migration", runs=2)


def test_the_suspension_commands_on_a_run(tmp_path, runs):
    run_benchmark("suspension", "dt", runs / "a", "--variants", "rk2:1.0", "--strain", "0.05",
                  "--out", "dt.csv", cwd=tmp_path)
    check_sidecar(tmp_path / "dt.csv", "suspension dt")
    run_benchmark("suspension", "fold-remedies", runs / "a", "--to", "0.5", "--variants", "base",
                  "--trace", "0", "--out", "fr.csv", cwd=tmp_path)
    check_sidecar(tmp_path / "fr.csv", "suspension fold-remedies")
    check_sidecar(tmp_path / "fr_trace.csv", "suspension fold-remedies")
    run_benchmark("suspension", "multirate", "--run", runs / "a", "--strain", "0.1", "--out", "mr.csv",
                  "--collision-nsub", "0", "--held", "all", "far", cwd=tmp_path)
    rows = list(csv.DictReader((tmp_path / "mr.csv").open()))
    assert [r["variant"] for r in rows] == ["global every stage", "global once per step", "far part once per step",
                                            "global every stage"]
    assert float(rows[3]["node_rms_vs_half_dt"]) == 0.0
    assert min(float(r["node_rms_vs_half_dt"]) for r in rows[1:3]) > 0.0
    # the pair collision alone, in the slit box of a committed run (the test runs' box is too small)
    run_benchmark("suspension", "multirate", "--run", ROOT / "data/suspension/phi12_xf0.5_n24_nsub2_r0.25_strat_s2",
                  "--strain", "0", "--collision-nsub", "1", "--collision-x0", "1.6", "--out", "unused.csv",
                  "--collision-out", "mrc.csv", "--held", "far", cwd=tmp_path)
    assert not (tmp_path / "unused.csv").exists()
    pair = list(csv.DictReader((tmp_path / "mrc.csv").open()))
    assert pair[1]["variant"] == "far part once per step"
    assert float(pair[2]["Delta_1_vs_half_dt"]) == 0.0 and float(pair[1]["Delta_1_vs_half_dt"]) != 0.0
    for out in ("mr.csv", "mrc.csv"):
        check_sidecar(tmp_path / out, "suspension multirate")
    # the engine against a baseline tree (this one: the same code through its CLI), the run's N only
    # (in reverse order: the held variants first)
    run_benchmark("suspension", "engine", "--baseline", ROOT, "--run", runs / "a", "--strain", "0.1",
                  "--large-n", "0", "--collision-nsub", "0", "--order", "reverse", "--out", "eng.csv",
                  cwd=tmp_path)
    rows = list(csv.DictReader((tmp_path / "eng.csv").open()))
    assert [r["variant"] for r in rows] == ["this code, all but the own surface held", "this code, far part held",
                                            "this code, every stage", "baseline"]
    assert [r["multirate"] for r in rows] == ["others", "far", "off", "off"] and len({r["case"] for r in rows}) == 1
    assert float(rows[-1]["speedup"]) == 1.0 and all(float(r["strain"]) == pytest.approx(0.1) for r in rows)
    assert all(int(r["steps"]) > 0 and float(r["capsule_strain_per_hour"]) > 0 for r in rows)
    check_sidecar(tmp_path / "eng.csv", "suspension engine")
    # the held variants and every stage in turns, one process
    run_benchmark("suspension", "alternate", "--run", runs / "a", "--large-n", "0", "--rounds", "2",
                  "--steps", "1", "--out", "alt.csv", cwd=tmp_path)
    rows = list(csv.DictReader((tmp_path / "alt.csv").open()))
    assert [r["variant"] for r in rows] == ["global every stage", "all but the own surface once per step",
                                            "far part once per step"]
    assert float(rows[0]["speedup_vs_every_stage"]) == 1.0
    assert all(float(r["ms_min"]) <= float(r["ms_per_capsule_step"]) <= float(r["ms_max"]) for r in rows)
    check_sidecar(tmp_path / "alt.csv", "suspension alternate")


def test_the_data_tools(tmp_path, runs):
    r = run_benchmark("tools", "compare-series", runs / "a", runs / "b", "--every", "0.1",
                      cwd=tmp_path)
    assert r.stdout.startswith("strain  max|dx|") and len(r.stdout.splitlines()) > 2
    run_benchmark("tools", "copy-runs", runs / "a", "--to", "copied", cwd=tmp_path)
    prov = json.loads((tmp_path / "copied/a/provenance.json").read_text())
    assert prov["records_to_strain"] == pytest.approx(0.3) and prov["copied_at_commit"]
    r = run_benchmark("tools", "soak", "--out", "soak", "--every", "0.1", "--", "python", "-c",
                      "import sys, time; print('step', file=sys.stderr); time.sleep(0.3)",
                      cwd=tmp_path, machine_speed=True)
    assert json.loads((tmp_path / "soak/summary.json").read_text())["progress_lines"] == 1
    for out in ("samples.csv", "summary.json"):
        check_sidecar(tmp_path / "soak" / out, "tools soak", speed=True)


def test_the_committed_data_have_sidecars_that_match(tmp_path):
    """Every CSV and JSON result in data/benchmarks/ has its sidecar; a file changed since (a
    copy, one byte more) or without one is named."""
    r = run_benchmark("tools", "check-sidecars", ROOT / "data/benchmarks", cwd=tmp_path)
    assert "each described by its sidecar" in r.stdout
    for f in sorted((ROOT / "data/benchmarks").rglob("*.json")):
        if f.name.endswith((".csv.json", ".json.json")):
            side = json.loads(f.read_text())
            assert side["regenerate"] and all("python -m benchmarks" in c for c in side["regenerate"])
    copy = tmp_path / "data"
    shutil.copytree(ROOT / "data/benchmarks", copy)
    with open(copy / "dt_sweep.csv", "a") as fh:
        fh.write("\n")
    (copy / "collide_dt.csv.json").unlink()
    r = run_benchmark("tools", "check-sidecars", copy, cwd=tmp_path, expect=1)
    assert "dt_sweep.csv.json: sha256" in r.stdout and "collide_dt.csv.json: missing" in r.stdout


# --- minutes: slow ---------------------------------------------------------------------------------

SLOW = {
    "bie timing": (["--out-dir", "."], ["scene_timing.csv"]),
    "bie bending --effect": (["--bending", "1e-3", "--nsub", "1", "--out", "effect.csv"], ["effect.csv"]),
    "slit kernel-accuracy": ([], ["results/benchmarks/slit_accuracy.csv"]),
    "slit kernel-speed": ([], ["results/benchmarks/slit_speed.csv"]),
    "slit kernel-floor": ([], ["results/benchmarks/slit_floor.csv"]),
    "slit table-migrate": (["--ca", "0.5", "--y0", "2"], ["results/benchmarks/slit_table_migrate.csv"]),
    "slit pair-velocities": ([], []),
    "slit pair-collision": ([], []),
    "hmc speed": (["--target", "0.05"], []),
    "hmc accuracy-vs-cost": (["--threads", "1", "--out", "hmc.pdf"], ["hmc.csv"]),
}


@pytest.mark.slow
@pytest.mark.parametrize("command", list(SLOW))
def test_a_long_command_runs(tmp_path, command):
    args, outputs = SLOW[command]
    words = command.split()
    run_benchmark(*[w for w in words if not w.startswith("--")], *[w for w in words if w.startswith("--")],
                  *args, cwd=tmp_path, timeout=1800)
    for out in outputs:
        check_sidecar(tmp_path / out, " ".join(w for w in words if not w.startswith("--")))


def test_every_command_is_run_here_or_named_as_hours_long():
    """The lists above cover every command of the one --help (so a new one needs its small mode)."""
    index = run_benchmark("--help", cwd=ROOT).stdout.split("commands:")[1]
    commands = set(re.findall(r"^    ((?:bie|slit|suspension|hmc|tools) [a-z-]+)", index, re.M))
    here = {c.removesuffix(" --effect") for c in (*SMALL, *SLOW)} | {
        "bie speed", "hmc agreement", "tools machine-speed", "bie bending", "slit migration",
        "suspension dt", "suspension fold-remedies", "suspension multirate", "suspension engine",
        "suspension alternate",
        "tools compare-series", "tools copy-runs",
        "tools soak", "tools check-sidecars"} | {" ".join(c) for c in HOURS}
    assert commands == here, commands ^ here


def test_seed_errors_is_the_two_seeds_chi2_of_each_estimator(tmp_path):
    """Two seeds: chi² = (d_1 − d_2)² / (σ_1² + σ_2²) of each run's own statistics, per species
    and estimator; the pooled row (one point) repeats it."""
    from hmc.suspension_runs import suspension_statistics
    from margio.tables import slit_width

    args, _, _ = SMALL["suspension seed-errors"]
    run_benchmark("suspension", "seed-errors", *args, cwd=tmp_path)
    rows = list(csv.DictReader(open(tmp_path / "se.csv")))
    per = [suspension_statistics([r], slit_width(0.197), until=200.0) for r in B_RUNS]
    assert [r["species"] for r in rows] == ["s", "f", "all"]
    pooled = {}
    for r in rows[:2]:
        sp = r["species"]
        d1, d2 = (st["dhat"][sp] for st in per)
        for est, key in (("slow_mode", "dhat_err"), ("batch", "dhat_err_batch"), ("capsules", "dhat_err_capsules")):
            e1, e2 = (st[key][sp] for st in per)
            want = (d1 - d2) ** 2 / (e1**2 + e2**2)
            assert float(r[f"chi2dof_{est}"]) == pytest.approx(want, rel=1e-9)
            pooled[est] = pooled.get(est, 0.0) + want
    for est, v in pooled.items():
        assert float(rows[2][f"chi2dof_{est}"]) == pytest.approx(v / 2, rel=1e-9)
