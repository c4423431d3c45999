"""The Snakemake workflow: rule graph of each preset, config validation, what a change reruns."""
from __future__ import annotations

import copy
import fcntl
import re

import pytest

from .conftest import PRESETS, ROOT, load_preset

STAGES = ["shape", "migrate", "migration_table", "collide", "collide_render", "collision_table", "hmc",
          "hmc_point", "master", "fig1", "fig2", "fig3", "fig4", "all"]


def expected_counts(cfg):
    """Jobs of `all` from the config alone (one job per unit of work)."""
    xf = len(cfg["xf"])
    points = sum(len(s["cases"]) for s in cfg["systems"].values()) * xf
    ncol = len(cfg["collide"]["pairs"]) * len(cfg["collide"]["offsets"])
    return {
        "shape": 2,
        "migrate": 2 * len(cfg["migrate"]["heights"]),
        "migration_table": 2,
        "collide": ncol - 1,  # the rendered s-f offset is collide_render
        "collide_render": 1,
        "collision_table": len(cfg["collide"]["pairs"]),  # sf writes both collision_sf and collision_fs
        "hmc": points * cfg["hmc"]["replicas"],
        "hmc_point": points,
        "master": points,
        "fig1": 1, "fig2": 1, "fig3": 1, "fig4": 1, "all": 1,
        **b_counts(cfg),
    }


def b_counts(cfg):
    """The B jobs fig2 waits for: none when it draws no B points; one calibration per drawn
    system whose runs allow one (X_f 0 and 0.5; 0.5 with calibration: joint) where it draws the
    calibrated model; with suspension.source: run also every run's segments and one statistics
    job per (system, X_f) of the drawn systems."""
    u, f2 = cfg["suspension"], cfg["figures"]["fig2"]
    if not f2["bi"]:
        return {}
    out = {}
    if f2["calibrated"]:
        joint = {s for s, v in cfg["systems"].items() if v.get("calibration") == "joint"}
        cal = sum(0.5 in u["runs"].get(s, []) and (s in joint or 0 in u["runs"].get(s, []))
                  for s in f2["systems"])
        if cal:
            out["calibrate"] = cal
    if u["source"] == "data":
        return out
    runs = sum(len(u["runs"].get(s, [])) for s in f2["systems"])
    segments = 1
    while segments * u["segment"] < u["strain"] * (1 - 1e-12):
        segments += 1
    if runs:
        out.update(suspension=runs * len(u["seeds"]) * segments, suspension_stats=runs)
    return out


@pytest.mark.parametrize("preset", PRESETS)
def test_dry_run_of_each_preset_resolves(project, preset):
    counts = project.job_counts("all", "--configfile", f"workflow/config/{preset}.yaml")
    assert counts == expected_counts(load_preset(preset))


def test_slit_geometry_runs_migrate_in_the_slit(project):
    """migrate.geometry: slit puts --geometry slit --confinement into every migrate job."""
    cfg = copy.deepcopy(load_preset("smoke"))
    cfg["migrate"]["geometry"] = "slit"
    name = project.write_config("slit.yaml", cfg)
    r = project.snakemake("-n", "-p", "all", "--configfile", name)
    jobs = [ln for ln in (r.stdout + r.stderr).splitlines() if "python -m bie migrate " in ln]
    assert jobs and all(f"--geometry slit --confinement {cfg['confinement']}" in j for j in jobs)
    r = project.snakemake("-n", "-p", "all", "--configfile", "workflow/config/smoke.yaml")
    jobs = [ln for ln in (r.stdout + r.stderr).splitlines() if "python -m bie migrate " in ln]
    assert jobs and all("--geometry wall" in j for j in jobs)


def test_every_job_has_a_log_a_benchmark_and_threads(project):
    r = project.snakemake("-n", "-p", "all", "--configfile", "workflow/config/smoke.yaml")
    blocks = re.split(r"\n(?=\[[^\]]+\]\n(?:local)?rule )", r.stdout + r.stderr)
    seen = set()
    for b in blocks:
        m = re.search(r"(?:local)?rule (\w+):", b)
        if not m or m.group(1) == "all":
            continue
        seen.add(m.group(1))
        assert re.search(r"\n\s+log: logs/", b), b
        assert re.search(r"\n\s+benchmark: logs/benchmarks/", b), b
        if "python -m bie" in b and "-table" not in b:
            assert "--threads 1" in b, b  # -c1 dry run: threads capped at 1
    assert seen == set(STAGES) - {"all"}


def test_failed_job_leaves_no_output(project):
    """A job that fails (here: a table with NaN) leaves no output file, and its log names the problem."""
    from hmc.synthetic import synthetic_tables

    synthetic_tables(project.path / "synth")
    t = project.path / "synth" / "migration_s.csv"
    lines = t.read_text().splitlines()
    t.write_text("\n".join(lines[:3] + ["nan,nan"] + lines[3:]) + "\n")
    cfg = copy.deepcopy(load_preset("smoke"))
    cfg["tables"]["external"] = "synth"
    name = project.write_config("synth.yaml", cfg)
    out = "results/hmc/phi04/A/xf0/r0.json"
    r = project.snakemake("-c1", out, "--configfile", name, check=False)
    assert r.returncode != 0
    assert not (project.path / out).exists()
    log = (project.path / "logs/hmc/phi04/A/xf0/r0.log").read_text()
    assert "migration_s.csv" in log and "NaN" in log, log


def test_default_preset_is_fast_and_fig2_needs_no_fig1_inputs(project):
    counts = project.job_counts("results/fig2.pdf")
    cfg = load_preset("fast")
    exp = expected_counts(cfg)
    assert counts["shape"] == 2 and counts["collision_table"] == exp["collision_table"]
    assert "fig1" not in counts and "fig3" not in counts and "fig4" not in counts
    n_a = len(cfg["xf"]) * len(cfg["figures"]["fig2"]["systems"])
    assert counts["hmc_point"] == n_a and counts["master"] == n_a


def test_presets_share_every_key():
    """A preset is complete: same key tree as the default one (no key silently inherited)."""
    def keys(d, prefix=""):
        out = set()
        for k, v in d.items():
            if k in ("overrides", "systems", "runs"):   # keyed by the user's names
                out.add(prefix + k)
            elif isinstance(v, dict):
                out |= keys(v, prefix + k + ".")
            else:
                out.add(prefix + k)
        return out
    ref = keys(load_preset("fast"))
    for p in PRESETS:
        assert keys(load_preset(p)) == ref, p


@pytest.mark.parametrize("edit, named", [
    (lambda c: c["hmc"].__setitem__("strian", 1000), "strian"),              # misspelt key
    (lambda c: c["collide"]["overrides"].__setitem__("sf", {"0.5": {"nusb": 3}}), "nusb"),
    (lambda c: c["systems"]["phi04"].__setitem__("xi", 1.5), "xi"),          # out of range
    (lambda c: c.__setitem__("xf", [0, 0.5, 1.2]), "xf"),
    (lambda c: c["bie"].__setitem__("nsub", 9), "nsub"),
    (lambda c: c["species"]["s"].pop("ca"), "ca"),                           # missing key
    (lambda c: c["systems"]["phi04"].__setitem__("n0", -0.1), "n0"),
    (lambda c: c["figures"]["fig1"].__setitem__("render_offset", 0.7), "figures.fig1.render_offset"),
    (lambda c: c.__setitem__("xf", [0.01, 0.5, 0.99, 1]), "xf"),             # no pure stiff suspension
    (lambda c: c["migrate"]["overrides"].__setitem__("2.25", {"tol": 0.1}), "migrate.overrides.2.25"),
    (lambda c: c["checks"].__setitem__("allow_unreliable", "yes"), "allow_unreliable"),  # not a boolean
    (lambda c: c.pop("checks"), "checks"),                                    # the switch must be explicit
    (lambda c: c["tables"].__setitem__("external", "no/such/folder"), "tables.external"),
    (lambda c: c["tables"].__setitem__("external", "workflow"), "lacks migration_s.csv"),  # a folder, no tables
    # what the schema lets through and a job would fail on, refused before any job
    (lambda c: c["systems"]["phi04"].__setitem__("n0", float("nan")), "systems.phi04.n0"),
    (lambda c: c["migrate"].__setitem__("heights", [1.5, 2, 2.0000001]), "migrate.heights"),
    (lambda c: c["hmc"].__setitem__("obs_every", c["hmc"]["strain"]), "hmc.obs_every"),
    (lambda c: c.__setitem__("xf", [0, 0.333, 1]), "not a whole number"),
    (lambda c: c["migrate"].__setitem__("geometry", "tube"), "geometry"),
    (lambda c: c["migrate"].update(geometry="slit", heights=[1.5, 2, 6]), "migrate.heights"),
])
def test_invalid_config_is_rejected_naming_the_key(project, edit, named):
    cfg = copy.deepcopy(load_preset("smoke"))
    edit(cfg)
    name = project.write_config("bad.yaml", cfg)
    r = project.snakemake("-n", "all", "--configfile", name, check=False)
    out = r.stdout + r.stderr
    assert r.returncode != 0
    assert named in out, out[-3000:]
    assert "Job stats" not in out and not (project.path / "results").exists()


def test_changing_one_collision_offset_reruns_only_that_branch(completed):
    project = completed
    cfg = load_preset("smoke")
    changed = copy.deepcopy(cfg)
    d = f"{cfg['collide']['offsets'][-1]:g}"
    changed["collide"]["overrides"] = {"ss": {d: {"x0": cfg["collide"]["x0"] + 1}}}
    name = project.write_config("changed.yaml", changed)
    counts = project.job_counts("all", "--configfile", name, "--rerun-triggers", "params")
    # the one collide job, the ss table, and only what reads collision_ss.csv
    assert counts.get("collide") == 1 and counts.get("collision_table") == 1
    for rule in ("shape", "migrate", "migration_table", "collide_render"):
        assert rule not in counts, counts
    r = project.snakemake("-n", "all", "--configfile", name, "--rerun-triggers", "params")
    assert f"results/bie/collide/ss/d{d}.json" in r.stdout
    # points that do not read Δ^ss (pure floppy, case A) are not rerun
    npoints = sum(len(s["cases"]) for s in cfg["systems"].values()) * len(cfg["xf"])
    pure_f_a = sum(1 for s in cfg["systems"].values() if "A" in s["cases"])
    assert counts["hmc_point"] == npoints - pure_f_a
    assert counts["master"] == npoints - pure_f_a


def test_changing_hmc_run_length_reruns_no_bie_job(completed):
    project = completed
    cfg = load_preset("smoke")
    changed = copy.deepcopy(cfg)
    changed["hmc"]["strain"] = cfg["hmc"]["strain"] * 2
    counts = project.job_counts("all", "--configfile", project.write_config("c.yaml", changed))
    assert set(counts) == {"hmc", "hmc_point", "fig2", "fig3", "fig4", "all"}, counts
    assert counts["hmc"] == expected_counts(cfg)["hmc"]


def test_forcerun_one_table_and_one_hmc_point(completed):
    project, base = completed, "base.yaml"
    counts = project.job_counts("results/tables/collision_sf.csv", "--configfile", base, "--forcerun",
                                "collision_table")
    assert counts == {"collision_table": 1}
    counts = project.job_counts("results/hmc/phi04/A/xf0.5.json", "--configfile", base, "--forcerun",
                                "results/hmc/phi04/A/xf0.5/r0.json")
    assert counts == {"hmc": 1, "hmc_point": 1}


def test_changing_one_migration_height_reruns_only_that_species(completed):
    cfg = load_preset("smoke")
    changed = copy.deepcopy(cfg)
    y = f"{cfg['migrate']['heights'][0]:g}"
    changed["migrate"]["overrides"] = {y: {"tol": cfg["migrate"]["tol"] / 2}}
    counts = completed.job_counts("all", "--configfile", completed.write_config("m.yaml", changed))
    assert counts["migrate"] == 2 and counts["migration_table"] == 2  # the height, for both species
    for rule in ("shape", "collide", "collide_render", "collision_table"):
        assert rule not in counts, counts


def test_a_preset_on_the_command_line_replaces_the_default_one(project):
    """--configfile replaces fast.yaml instead of being merged into it: a preset with one system
    gets the jobs of one system (a merge would bring fast.yaml's second system back)."""
    cfg = copy.deepcopy(load_preset("smoke"))
    cfg["systems"].pop("phi12")
    cfg["figures"]["fig2"]["systems"] = ["phi04"]
    cfg["figures"]["fig5"]["system"] = "phi04"      # every reference to the system removed
    name = project.write_config("one_system.yaml", cfg)
    assert "phi12" in load_preset("fast")["systems"]
    r = project.snakemake("-n", "all", "--configfile", name)
    assert "results/hmc/phi12" not in r.stdout
    assert project.job_counts("all", "--configfile", name) == expected_counts(cfg)


def test_default_profile_is_loaded_and_resumes(project):
    """Snakemake loads profiles/default (a link to workflow/profiles/default) in the repository root;
    it sets rerun-incomplete, so a run stopped by Ctrl-C or kill -9 resumes with the same command."""
    import yaml

    from .conftest import ROOT

    prof = yaml.safe_load((ROOT / "profiles" / "default" / "config.yaml").read_text())
    assert prof["rerun-incomplete"] is True
    (project.path / "profiles").symlink_to(ROOT / "profiles")
    r = project.snakemake("-n", "all", "--configfile", "workflow/config/smoke.yaml")
    assert "Using workflow specific profile profiles/default" in r.stdout + r.stderr


def test_second_run_in_the_same_directory_is_refused_before_any_job(project):
    """While one run executes jobs (it holds .snakemake/margination.run.lock), another run in the
    directory stops before its first job, naming the holder: Snakemake >= 9.17 removes every run's
    lock files when any run ends, so its own lock does not keep a third run out."""
    from hmc.synthetic import synthetic_tables

    synthetic_tables(project.path / "synth")
    cfg = copy.deepcopy(load_preset("smoke"))
    cfg["tables"]["external"] = "synth"
    name = project.write_config("synth.yaml", cfg)
    out = "results/hmc/phi04/A/xf0/r0.json"
    lock = project.path / ".snakemake" / "margination.run.lock"
    lock.parent.mkdir(parents=True)
    with open(lock, "w") as fh:
        fh.write("pid 12345\n")
        fh.flush()
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)  # as a run in progress holds it
        r = project.snakemake("-c1", out, "--configfile", name, check=False)
    err = r.stdout + r.stderr
    assert r.returncode != 0
    assert "another snakemake run (pid 12345) is executing jobs" in err, err[-3000:]
    assert not (project.path / out).exists() and not (project.path / "logs/hmc").exists()
    # the lock goes with its holder: the same command then runs
    project.snakemake("-c1", out, "--configfile", name)
    assert (project.path / out).exists()


def test_editing_the_figure_helpers_redraws_every_figure_and_nothing_else(tmp_path):
    """_figs.py is imported by the figure scripts, not named as their script, so Snakemake's code
    trigger cannot see it: it is an input of each figure rule, and an edit (style, captions)
    redraws the figures and reruns no simulation.  (Snakemake >= 9.18 compares checksums: a
    touch alone reruns nothing, an edit does.)"""
    import shutil

    from .conftest import Project

    project = Project(tmp_path)
    (tmp_path / "workflow").unlink()  # a copy, so that the test may edit it
    shutil.copytree(ROOT / "workflow", tmp_path / "workflow")
    base = project.write_config("base.yaml", load_preset("smoke"))
    project.fake_complete(base)
    with open(tmp_path / "workflow" / "scripts" / "_figs.py", "a") as f:
        f.write("# an edit\n")
    counts = project.job_counts("all", "--configfile", base)
    assert set(counts) == {"fig1", "fig2", "fig3", "fig4", "all"}, counts
