"""The workflow's B stage: suspension segments, their statistics and the calibration."""
from __future__ import annotations

import copy
import json
import re

import pytest

from .conftest import load_preset


def _segments(u):
    n = 1
    while n * u["segment"] < u["strain"] * (1 - 1e-12):
        n += 1
    return n


def test_paper_b_series_dry_run(project):
    """Every (system, X_f, seed) of the paper preset is a chain of strain/segment jobs; one
    statistics job per (system, X_f); one calibration per system with X_f 0 and 0.5."""
    cfg = load_preset("paper")
    u = cfg["suspension"]
    counts = project.job_counts("suspension_all", "--configfile", "workflow/config/paper.yaml")
    runs = sum(len(x) for x in u["runs"].values())
    assert counts["suspension"] == runs * len(u["seeds"]) * _segments(u)
    assert counts["suspension_stats"] == runs
    assert counts["calibrate"] == sum({0, 0.5} <= set(x) for x in u["runs"].values())


def test_suspension_preset_is_the_fast_model_with_the_b_series(project):
    """workflow/config/suspension.yaml differs from fast.yaml only in its name, the B series
    (simulated at fast's mesh: like with like) and what the figures draw of it; its dry run
    schedules every run's segments and a config error in it is named."""
    fast, sus = load_preset("fast"), load_preset("suspension")
    for key in set(fast) | set(sus):
        if key not in ("preset", "suspension", "figures"):
            assert sus[key] == fast[key], key
    assert {k: v for k, v in sus["figures"].items() if k not in ("fig2", "fig5")} == \
        {k: v for k, v in fast["figures"].items() if k not in ("fig2", "fig5")}
    u = sus["suspension"]
    assert u["source"] == "run" and u["nsub"] == sus["bie"]["nsub"] and sus["figures"]["fig2"]["bi"]
    assert {s: sorted(x) for s, x in u["runs"].items()} == {"phi04": [0, 0.25, 0.5, 0.75, 1],
                                                            "phi12": [0, 0.25, 0.5, 0.75, 1]}
    counts = project.job_counts("suspension_all", "--configfile", "workflow/config/suspension.yaml")
    assert counts["suspension"] == 10 * len(u["seeds"]) * _segments(u) and counts["calibrate"] == 2
    cfg = copy.deepcopy(sus)
    cfg["suspension"]["nsub"] = 3
    name = project.write_config("bad.yaml", cfg)
    r = project.snakemake("-n", "all", "--configfile", name, check=False)
    assert r.returncode != 0 and "suspension.nsub" in r.stdout + r.stderr


def test_segment_jobs_continue_the_checkpoint_with_the_configured_options(project):
    r = project.snakemake("-n", "-p", "results/suspension/phi12/xf0.5.json",
                          "--configfile", "workflow/config/fast.yaml")
    jobs = [ln for ln in (r.stdout + r.stderr).splitlines() if "python -m bie suspension " in ln]
    u = load_preset("fast")["suspension"]
    point = {**u, **u["overrides"].get("phi12", {}).get("0.5", {})}   # this X_f's settings
    assert len(jobs) == len(point["seeds"]) * _segments(u)
    for j in jobs:
        assert "--resume" in j and "checkpoint.npz" in j          # picks up a checkpoint if any
        assert f"--n {u['n']} " in j and f"--dt-factor {u['dt_factor']} " in j
        assert f"--start {point['start']} " in j
        assert "--repulsion {} {} ".format(*point["repulsion"]) in j
        assert "--phi 0.12 " in j and "--xf 0.5 " in j


def _suspension_jobs(project, cfg, *targets):
    """The `python -m bie suspension` command lines of a dry run of cfg for the targets."""
    r = project.snakemake("-n", "-p", *targets, "--configfile", project.write_config("ov.yaml", cfg))
    return [ln for ln in (r.stdout + r.stderr).splitlines() if "python -m bie suspension " in ln]


def test_overrides_set_one_run_s_repulsion(project):
    """suspension.overrides.<system>.<X_f>.repulsion reaches that X_f's jobs only; an override of
    an X_f that is not run is named."""
    cfg = copy.deepcopy(load_preset("fast"))
    cfg["suspension"].update(source="run", runs={"phi12": [0.5, 1]},
                             overrides={"phi12": {"1": {"repulsion": [0.25, 1.0]}}})
    jobs = _suspension_jobs(project, cfg, "results/suspension/phi12/xf1.json", "results/suspension/phi12/xf0.5.json")
    assert jobs and all(("--repulsion 0.25 1.0 " in j) == ("--xf 1.0 " in j) for j in jobs)
    assert any("--xf 0.5 " in j and "--repulsion 0.1 1.0 " in j for j in jobs)
    cfg["suspension"]["overrides"] = {"phi12": {"0.25": {"repulsion": [0.25, 1.0]}}}
    name = project.write_config("bad.yaml", cfg)
    r = project.snakemake("-n", "all", "--configfile", name, check=False)
    assert r.returncode != 0 and "suspension.overrides.phi12" in r.stdout + r.stderr


def test_the_runs_scheme_is_the_sections_or_bie_s_and_an_override_s(project):
    """suspension.scheme (default bie.scheme) and suspension.overrides.<system>.<X_f>.scheme reach
    the jobs; a scheme that bie does not have is named."""
    cfg = copy.deepcopy(load_preset("fast"))
    cfg["suspension"].update(source="run", runs={"phi12": [0.5, 1]}, overrides={})
    cfg["suspension"].pop("scheme", None)
    targets = ("results/suspension/phi12/xf1.json", "results/suspension/phi12/xf0.5.json")
    jobs = _suspension_jobs(project, cfg, *targets)
    assert jobs and all(f"--scheme {cfg['bie']['scheme']} " in j for j in jobs)
    cfg["suspension"].update(scheme="rkc4", overrides={"phi12": {"1": {"scheme": "rk3"}}})
    jobs = _suspension_jobs(project, cfg, *targets)
    assert jobs and all(("--scheme rk3 " in j) == ("--xf 1.0 " in j) for j in jobs)
    assert any("--xf 0.5 " in j and "--scheme rkc4 " in j for j in jobs)
    cfg["suspension"]["scheme"] = "rk9"
    r = project.snakemake("-n", "all", "--configfile", project.write_config("bad.yaml", cfg),
                          check=False)
    assert r.returncode != 0 and "suspension" in r.stdout + r.stderr and "rk9" in r.stdout + r.stderr


def test_overrides_set_one_run_s_seeds(project):
    """suspension.overrides.<system>.<X_f>.seeds: that X_f runs (and its statistics combine)
    those seeds, the others suspension.seeds."""
    cfg = copy.deepcopy(load_preset("fast"))
    cfg["suspension"].update(source="run", runs={"phi12": [0, 0.5]}, seeds=[1],
                             overrides={"phi12": {"0": {"seeds": [1, 2, 5]}}})
    jobs = _suspension_jobs(project, cfg, "results/suspension/phi12/xf0.json", "results/suspension/phi12/xf0.5.json")
    seeds = {xf: {int(j.split("--seed ")[1].split()[0]) for j in jobs if f"--xf {xf} " in j}
             for xf in ("0.0", "0.5")}
    assert seeds == {"0.0": {1, 2, 5}, "0.5": {1}}
    assert len(jobs) == 4 * _segments(cfg["suspension"])
    cfg["suspension"]["overrides"] = {"phi12": {"0": {"seeds": []}}}
    name = project.write_config("bad.yaml", cfg)
    r = project.snakemake("-n", "all", "--configfile", name, check=False)
    assert r.returncode != 0 and "seeds" in r.stdout + r.stderr


def test_the_stopping_rule_reaches_the_jobs_only_where_set(project):
    """suspension.target_error / decorrelations become --target-error / --decorrelations of every
    segment; unset (null), the jobs run to their strain; a rule that is not > 0 is named."""
    cfg = copy.deepcopy(load_preset("fast"))
    cfg["suspension"].update(source="run", runs={"phi12": [0.5]}, overrides={})
    target = "results/suspension/phi12/xf0.5.json"
    jobs = _suspension_jobs(project, cfg, target)
    assert jobs and not any("--target-error" in j or "--decorrelations" in j for j in jobs)
    cfg["suspension"].update(target_error=0.005, decorrelations=20)
    jobs = _suspension_jobs(project, cfg, target)
    assert jobs and all("--target-error 0.005 --decorrelations 20 " in j for j in jobs)
    cfg["suspension"]["target_error"] = 0
    r = project.snakemake("-n", "all", "--configfile", project.write_config("bad.yaml", cfg),
                          check=False)
    assert r.returncode != 0 and "target_error" in r.stdout + r.stderr


def test_the_multirate_setting_reaches_the_jobs_only_where_set(project):
    """suspension.multirate: others (or far) becomes --multirate others of every segment; off
    (the default) leaves the command as it was; a setting the CLI does not have is named."""
    cfg = copy.deepcopy(load_preset("fast"))
    cfg["suspension"].update(source="run", runs={"phi12": [0.5]}, overrides={})
    target = "results/suspension/phi12/xf0.5.json"
    jobs = _suspension_jobs(project, cfg, target)
    assert jobs and not any("--multirate" in j for j in jobs)
    for hold in ("others", "far"):
        cfg["suspension"]["multirate"] = hold
        jobs = _suspension_jobs(project, cfg, target)
        assert jobs and all(f"--multirate {hold}" in j for j in jobs)
    cfg["suspension"]["multirate"] = "all"
    r = project.snakemake("-n", "all", "--configfile", project.write_config("bad.yaml", cfg),
                          check=False)
    assert r.returncode != 0 and "multirate" in r.stdout + r.stderr


def test_overrides_set_one_run_s_start(project):
    """suspension.overrides.<system>.<X_f>.start: that X_f's jobs start so, the others as
    suspension.start; a start that is neither random nor stratified is named."""
    cfg = copy.deepcopy(load_preset("fast"))
    cfg["suspension"].update(source="run", runs={"phi12": [0, 0.5]}, start="random",
                             overrides={"phi12": {"0.5": {"start": "stratified"}}})
    jobs = _suspension_jobs(project, cfg, "results/suspension/phi12/xf0.json", "results/suspension/phi12/xf0.5.json")
    assert jobs and all(("--start stratified " in j) == ("--xf 0.5 " in j) for j in jobs)
    assert any("--xf 0.0 " in j and "--start random " in j for j in jobs)
    cfg["suspension"]["overrides"] = {"phi12": {"0.5": {"start": "sorted"}}}
    name = project.write_config("bad.yaml", cfg)
    r = project.snakemake("-n", "all", "--configfile", name, check=False)
    assert r.returncode != 0 and "sorted" in r.stdout + r.stderr


def test_committed_statistics_of_other_seeds_are_named(project):
    """source: data: the committed statistics must combine exactly the preset's seeds of that
    X_f (phi12 X_f 0: seeds 1 and 2 in fast); asking for others is named, not silently read."""
    cfg = copy.deepcopy(load_preset("fast"))
    cfg["suspension"]["overrides"]["phi12"]["0"]["seeds"] = [1, 2, 3]
    name = project.write_config("bad.yaml", cfg)
    r = project.snakemake("-n", "all", "--configfile", name, check=False)
    out = r.stdout + r.stderr
    assert r.returncode != 0 and "suspension.runs.phi12" in out and "[('random', 1), ('random', 2)]" in out, out[-2000:]


def test_a_start_a_seed_runs_each_pair_in_its_own_folder(project):
    """overrides.<system>.<X_f>.start as a list: one start a seed, each (start, seed) a run in
    <start>_s<seed> with that start and seed, and the statistics' burn-in the point's; a list of
    another length, two starts without a burn-in and a pair given twice are named."""
    cfg = copy.deepcopy(load_preset("fast"))
    cfg["suspension"].update(source="run", runs={"phi04": [0.5]}, strain=10, segment=10,
                             overrides={"phi04": {"0.5": {"seeds": [1, 2, 1], "start": ["random", "random", "inverted"],
                                                          "burn_in": 5}}})
    r = project.snakemake("-n", "-p", "results/suspension/phi04/xf0.5.json", "--configfile",
                          project.write_config("ov.yaml", cfg))
    out = r.stdout + r.stderr
    jobs = [ln for ln in out.splitlines() if "python -m bie suspension " in ln]
    runs = sorted((re.search(r"--start (\w+)", j)[1], re.search(r"--seed (\d+)", j)[1],
                   re.search(r"--out (\S+)", j)[1]) for j in jobs)
    assert runs == [("inverted", "1", "results/suspension/phi04/xf0.5/inverted_s1/run"),
                    ("random", "1", "results/suspension/phi04/xf0.5/random_s1/run"),
                    ("random", "2", "results/suspension/phi04/xf0.5/random_s2/run")], out[-2000:]
    bad = {"length": ({"seeds": [1, 2], "start": ["random"], "burn_in": 5}, "one a seed"),
           "burn-in": ({"seeds": [1, 2], "start": ["random", "inverted"]}, "set burn_in"),
           "twice": ({"seeds": [1, 1], "start": ["random", "random"]}, "listed twice")}
    for key, (override, named) in bad.items():
        cfg["suspension"]["overrides"] = {"phi04": {"0.5": override}}
        r = project.snakemake("-n", "all", "--configfile", project.write_config("bad.yaml", cfg), check=False)
        assert r.returncode != 0 and named in r.stdout + r.stderr, (key, (r.stdout + r.stderr)[-2000:])


@pytest.mark.parametrize("edit, named", [
    (lambda u: u["runs"].__setitem__("phi99", [0]), "suspension.runs.phi99"),
    (lambda u: u["runs"].__setitem__("phi04", [0, 0.3]), "not a whole number"),
    (lambda u: u.__setitem__("segment", 10 * u["strain"]), "suspension.segment"),
    (lambda u: u.__setitem__("checkpoint_every", u["segment"] * 2), "suspension.checkpoint_every"),
    (lambda u: u.__setitem__("seeds", []), "seeds"),
    (lambda u: u.__setitem__("repulsion", [0.1]), "repulsion"),
    (lambda u: u.pop("minutes_per_strain"), "minutes_per_strain"),
    (lambda u: u.__setitem__("source", "both"), "source"),
    (lambda u: u.__setitem__("start", "sorted"), "start"),
    (lambda u: u.__setitem__("nsub", 2), "suspension.nsub"),           # smoke tables: nsub 1
    (lambda u: u.update(source="data", runs={"phi04": [0.25]}), "suspension.runs.phi04"),  # no such data
])
def test_suspension_config_errors_are_named(project, edit, named):
    cfg = copy.deepcopy(load_preset("smoke"))
    edit(cfg["suspension"])
    name = project.write_config("bad.yaml", cfg)
    r = project.snakemake("-n", "suspension_all", "--configfile", name, check=False)
    out = r.stdout + r.stderr
    assert r.returncode != 0 and named in out, out[-3000:]
    assert "Job stats" not in out


def test_smoke_chain_runs_resumes_and_gives_statistics(project):
    """Two segment jobs (the second with --resume), then the statistics of the run; a lost
    marker reruns only its segment, which finds the run already there.  NUMBA_NUM_THREADS=1 in
    the caller's environment does not refuse the jobs' two threads: each job sets its own."""
    target = "results/suspension/phi04/xf0.5.json"
    project.snakemake("-c2", target, "--configfile", "workflow/config/smoke.yaml", timeout=900,
                      env={"NUMBA_NUM_THREADS": "1"})
    base = project.path / "results/suspension/phi04/xf0.5/s1"
    assert (base / "upto3.json").exists() and (base / "upto6.json").exists()
    assert "--resume" in (project.path / "logs/suspension/phi04/xf0.5/s1/upto6.log").read_text()
    s = json.loads((base / "upto6.json").read_text())
    assert s["status"] == "finished" and s["strain"] == 6 and s["resumed"]
    assert [x["threads"] for x in s["sessions"]] == [2, 2]  # the job's threads, not the caller's 1
    st = json.loads((project.path / target).read_text())
    assert st["method"] == "BI" and set(st["dhat"]) == {"s", "f"} and st["n"] == 4
    assert all(0 < st["dhat"][a] < 1 and st["dhat_err"][a] > 0 for a in "sf")
    assert len(st["nhat"]["s"]) == 4
    (base / "upto6.json").unlink()
    (project.path / target).unlink()
    counts = project.job_counts(target, "--configfile", "workflow/config/smoke.yaml")
    assert counts == {"suspension": 1, "suspension_stats": 1}
    project.snakemake("-c2", target, "--configfile", "workflow/config/smoke.yaml", timeout=900)
    again = json.loads((base / "upto6.json").read_text())
    assert again["resumed"] and again["steps"] == s["steps"]     # nothing left to integrate


def test_a_run_a_fold_ended_runs_no_more_segments(project):
    """suspension.on_fold: end_run.  A segment whose marker says the run was ended by a fold
    (as workflow/scripts/suspension_fold.py writes it after bie's fold check stopped the run)
    ends the chain: the next segment copies that marker and runs no bie job, and the
    statistics take the run as far as it got."""
    cfg = load_preset("smoke")
    cfg["suspension"]["on_fold"] = "end_run"
    name = project.write_config("fold.yaml", cfg)
    base = project.path / "results/suspension/phi04/xf0.5/s1"
    project.snakemake("-c2", "results/suspension/phi04/xf0.5/s1/upto3.json", "--configfile", name,
                      timeout=900)
    m = json.loads((base / "upto3.json").read_text())
    (base / "upto3.json").write_text(json.dumps({**m, "ended_by_fold": True}))
    target = "results/suspension/phi04/xf0.5.json"
    project.snakemake("-c2", target, "--configfile", name, timeout=900)
    last = json.loads((base / "upto6.json").read_text())
    assert last["ended_by_fold"] and last["strain"] == 3
    log = (project.path / "logs/suspension/phi04/xf0.5/s1/upto6.log").read_text()
    assert "suspension_fold.py ended" in log and "bie suspension" not in log
    assert json.loads((project.path / target).read_text())["strain"] == [3.0]


def test_calibrated_parameters_make_the_model_wait_for_the_b_runs(project):
    """systems.phi12.parameters: calibrated: the phi12 model jobs read the calibration of the
    B statistics (--calibration, no --n0/--xi): the committed ones (suspension.source: data, no
    suspension job) or those of its suspension chain (source: run); phi04 keeps its numbers;
    calibrated without B runs of X_f 0 and 0.5 is refused naming the key."""
    cfg = copy.deepcopy(load_preset("fast"))
    cfg["systems"]["phi12"]["parameters"] = "calibrated"
    name = project.write_config("cal.yaml", cfg)
    r = project.snakemake("-n", "-p", "results/master/phi12/A/xf0.5.json", "results/master/phi04/A/xf0.5.json",
                          "--configfile", name)
    out = r.stdout + r.stderr
    cmds = [ln for ln in out.splitlines() if "python -m hmc master " in ln]
    assert len(cmds) == 2
    (c12,) = [c for c in cmds if "--calibration results/suspension/phi12/calibration.json" in c]
    assert "--n0" not in c12 and "--xi" not in c12
    (c04,) = [c for c in cmds if "--calibration" not in c]
    assert "--n0 0.026 --xi 0.23" in c04
    assert cfg["suspension"]["source"] == "data"
    counts = project.job_counts("results/master/phi12/A/xf0.5.json", "--configfile", name)
    assert counts["calibrate"] == 1 and "suspension_stats" not in counts and "suspension" not in counts
    cfg["suspension"]["source"] = "run"
    name = project.write_config("cal_run.yaml", cfg)
    counts = project.job_counts("results/master/phi12/A/xf0.5.json", "--configfile", name)
    assert counts["calibrate"] == 1 and counts["suspension_stats"] == 2 and counts["suspension"] > 0
    cfg["suspension"].update(runs={"phi12": [0]}, overrides={})
    name = project.write_config("bad.yaml", cfg)
    r = project.snakemake("-n", "all", "--configfile", name, check=False)
    assert r.returncode != 0 and "systems.phi12.parameters" in r.stdout + r.stderr


def test_joint_calibration_needs_only_the_mixture(project):
    """systems.<name>.calibration: joint calibrates from the X_f 0.5 run alone (one statistics
    job feeds the calibration); two_step with the same runs is refused naming the key, and an
    unknown method is a schema error."""
    cfg = copy.deepcopy(load_preset("fast"))
    cfg["systems"]["phi12"].update(parameters="calibrated", calibration="joint")
    cfg["suspension"].update(source="run", runs={"phi12": [0.5]}, overrides={})
    name = project.write_config("joint.yaml", cfg)
    counts = project.job_counts("results/master/phi12/A/xf0.5.json", "--configfile", name)
    assert counts["calibrate"] == 1 and counts["suspension_stats"] == 1
    cfg["systems"]["phi12"]["calibration"] = "two_step"
    name = project.write_config("bad.yaml", cfg)
    r = project.snakemake("-n", "all", "--configfile", name, check=False)
    out = r.stdout + r.stderr
    assert r.returncode != 0 and "systems.phi12.parameters" in out and "joint" in out, out[-2000:]
    cfg["systems"]["phi12"]["calibration"] = "both"
    name = project.write_config("bad2.yaml", cfg)
    r = project.snakemake("-n", "all", "--configfile", name, check=False)
    assert r.returncode != 0 and "calibration" in r.stdout + r.stderr


def test_committed_b_statistics_must_match_the_preset(project):
    """source: data takes the committed statistics only where they were made like the preset's
    model (mesh, capsules, volume fraction): fast matches; the smoke mesh (nsub 1) is named."""
    assert project.job_counts("results/suspension/phi12/calibration.json", "--configfile",
                              "workflow/config/fast.yaml").get("calibrate") == 1
    cfg = copy.deepcopy(load_preset("smoke"))
    cfg["suspension"].update(source="data", runs={"phi12": [0, 0.5]})
    name = project.write_config("bad.yaml", cfg)
    r = project.snakemake("-n", "all", "--configfile", name, check=False)
    out = r.stdout + r.stderr
    assert r.returncode != 0 and "suspension.runs.phi12" in out and "nsub 2, this preset has 1" in out, out[-2000:]


def test_fig5_reads_the_committed_b_runs(project):
    """fig5 is one job on the committed runs of figures.fig5 and the tables; an unknown system
    or a key that is no X_f is named."""
    counts = project.job_counts("results/fig5.pdf", "--configfile", "workflow/config/smoke.yaml")
    assert counts.get("fig5") == 1
    for edit, named in ((lambda f: f.__setitem__("system", "phi99"), "figures.fig5.system"),
                        (lambda f: f["runs"].__setitem__("half", ["x"]), "figures.fig5.runs.half")):
        cfg = copy.deepcopy(load_preset("smoke"))
        edit(cfg["figures"]["fig5"])
        name = project.write_config("bad.yaml", cfg)
        r = project.snakemake("-n", "results/fig5.pdf", "--configfile", name, check=False)
        assert r.returncode != 0 and named in r.stdout + r.stderr
