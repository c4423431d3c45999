"""The mixtures rules (workflow/rules/mixtures.smk): species declared as data, with their sizes.

The paper's binary declared as a list of two species of radius a goes through the same bie and
hmc commands as the binary's own rules: its tables are byte-equal to results/tables and its
master equation's d̂ equal to the binary's, bit for bit (smoke preset).  Bad declarations stop the
workflow before any job with a one-line reason.
"""
import json

import pytest

from .conftest import load_preset

SMOKE = load_preset("smoke")


def _binary_as_species():
    return {"mixtures": {
        "species": {"s": {"ca": SMOKE["species"]["s"]["ca"], "radius": 1.0, "label": "stiff"},
                    "f": {"ca": SMOKE["species"]["f"]["ca"], "radius": 1.0, "label": "floppy"}},
        "heights": {"s": SMOKE["migrate"]["heights"], "f": SMOKE["migrate"]["heights"]},
        "offsets": SMOKE["collide"]["offsets"],
        "n0": SMOKE["systems"]["phi04"]["n0"], "xi": SMOKE["systems"]["phi04"]["xi"],
        "points": {"x0.5": {"s": 0.5, "f": 0.5}},
        "vary": "f", "profile": "x0.5"}}


def test_the_binary_declared_as_a_species_list_gives_bit_equal_tables_and_dhat(project):
    over = project.write_config("binary_species.yaml", _binary_as_species())
    cfg = ["--configfile", "workflow/config/smoke.yaml", over]
    tables = ["migration_s.csv", "migration_f.csv", "collision_ss.csv", "collision_ff.csv", "collision_sf.csv",
              "collision_fs.csv"]
    project.snakemake("-c2", "results/master/phi04/A/xf0.5.json", "results/mixtures/x0.5/master.json",
                      *[f"results/mixtures/tables/{t}" for t in tables], *cfg, timeout=1200)
    for t in tables:
        assert (project.path / "results/mixtures/tables" / t).read_bytes() == \
            (project.path / "results/tables" / t).read_bytes(), t
    binary = json.loads((project.path / "results/master/phi04/A/xf0.5.json").read_text())
    mixture = json.loads((project.path / "results/mixtures/x0.5/master.json").read_text())
    assert mixture["species"] == ["s", "f"] and mixture["radii"] == {"s": 1.0, "f": 1.0}
    assert mixture["dhat"] == binary["dhat"]
    assert mixture["nhat_binned"] == binary["nhat_binned"]


def test_the_platelet_overlay_plans_every_species_and_pair(project):
    counts = project.job_counts("results/fig6.pdf", "--configfile", "workflow/config/platelets.yaml")
    # 3 species: 3 shapes, 7 + 10 + 6 heights, 6 unordered pairs x 8 offsets, 3 + 9 tables, 5 points at
    # xi and at the one xi_compare
    assert counts == {"mix_shape": 3, "mix_migrate": 23, "mix_migration_table": 3, "mix_collide": 48,
                      "mix_collision_table": 9, "mix_master": 5, "mix_master_xi": 5, "mix_hmc": 1,
                      "fig6": 1}
    r = project.snakemake("-n", "-p", "results/fig6.pdf", "--configfile", "workflow/config/platelets.yaml")
    out = r.stdout + r.stderr
    # the platelet-red-cell pair at the smallest offset, 0.0625 (r_p + r_r)/2 = 0.046875 a, from
    # x0 = 5 (r_p + r_r)/2
    assert "--ca 0.5 0.05 --radii 1.0 0.5 --offset 0.046875 --x0 3.75 --x-end 3.75" in out
    assert "--fractions r=0.94,p=0.05,w=0.01 --radii r=1.0,p=0.5,w=1.5" in out


@pytest.mark.parametrize("change,message", [
    ({"species": {"r": {"ca": 0.5, "radius": 1.0, "label": "red"}, "rb": {"ca": 0.1, "radius": 0.5, "label": "x"}},
      "heights": {"r": [1.5, 2], "rb": [1, 2]}}, "begins the other"),
    ({"points": {"a": {"r": 0.5, "q": 0.5}}, "profile": "a"}, "species not declared: \\['q'\\]"),
    ({"points": {"a": {"r": 0.5, "p": 0.4}}, "profile": "a"}, "sum to 0.9"),
    ({"heights": {"r": [1.25, 2], "p": [0.4, 2]}}, "outside \\(r, H/2\\]"),
    ({"vary": "q"}, "not a declared species"),
    ({"profile": "nope"}, "not a mixtures.points entry"),
    ({"profile": None}, "needs both vary and profile"),
])
def test_a_bad_mixture_declaration_is_refused_before_any_job(project, change, message):
    import re

    import yaml

    from .conftest import ROOT

    mix = yaml.safe_load((ROOT / "workflow/config/platelets.yaml").read_text())["mixtures"]
    mix = {k: v for k, v in {**mix, **change}.items() if v is not None}
    over = project.write_config("bad.yaml", {"mixtures": mix})
    r = project.snakemake("-n", "results/fig6.pdf", "--configfile", over, check=False)
    assert r.returncode != 0 and re.search(message, r.stdout + r.stderr), (r.stdout + r.stderr)[-2000:]


def test_the_prediction_overlay_builds_only_the_pairs_its_points_need_and_no_fig6(project):
    targets = ["results/mixtures/ca0.1_0.5/master.json", "results/mixtures/ca0.3_0.4/master.json"]
    counts = project.job_counts(*targets, "--configfile", "workflow/config/prediction.yaml")
    # 4 species of radius a, 7 heights each; of the 10 unordered pairs only the 6 within a point
    assert counts == {"mix_shape": 4, "mix_migrate": 28, "mix_migration_table": 4, "mix_collide": 48,
                      "mix_collision_table": 8, "mix_master": 2}
    r = project.snakemake("-n", "results/fig6.pdf", "--configfile", "workflow/config/prediction.yaml", check=False)
    assert r.returncode != 0 and "fig6" in r.stdout + r.stderr


def test_fig7_plans_the_b_points_with_the_runs_fractions(project):
    """The platelet overlay's B point (red cells and platelets, no white cells) is a point of its
    own: its fractions are the run's, its master equation needs only the r and p tables."""
    counts = project.job_counts("results/fig7.pdf", "--configfile", "workflow/config/platelets.yaml")
    assert counts == {"mix_shape": 2, "mix_migrate": 17, "mix_migration_table": 2, "mix_collide": 24,
                      "mix_collision_table": 4, "mix_master": 1, "mix_master_xi": 1, "fig7": 1}
    r = project.snakemake("-n", "-p", "results/fig7.pdf", "--configfile", "workflow/config/platelets.yaml")
    assert "--fractions p=0.2,r=0.8 --radii p=0.5,r=1.0" in r.stdout + r.stderr
    counts = project.job_counts("results/fig7.pdf", "--configfile", "workflow/config/prediction.yaml")
    assert counts["mix_master"] == 2 and counts["mix_master_xi"] == 2 and counts["fig7"] == 1


@pytest.mark.parametrize("entry,message", [
    ({"ca0.1_0.5": {"stats": "data/suspension/stats/pred_phi04_ca0.1_0.5.json", "species": ["f5", "s1"]}},
     "capsule kind 1 has Ca 0.1 and radius 1; f5 is declared with Ca 0.5"),
    ({"ca0.1_0.5": {"stats": "data/suspension/stats/pred_phi04_ca0.3_0.4.json", "species": ["s1", "f5"]}},
     "capsule kind 1 has Ca 0.3"),
    ({"ca0.1_0.5": {"stats": "data/suspension/stats/pred_phi04_ca0.1_0.5.json", "species": ["s1", "q"]}},
     "species not declared: \\['q'\\]"),
    ({"ca0.1_0.5": {"stats": "nowhere.json", "species": ["s1", "f5"]}}, "no file nowhere.json"),
    ({"ca0.3_0.4": {"stats": "xf0.25.json", "species": ["s3", "f4"]}},
     "the run's fractions \\{'s3': 0.75, 'f4': 0.25\\} \\(X_f 0.25\\) are not mixtures.points.ca0.3_0.4's"),
])
def test_a_b_entry_of_another_suspension_is_refused_before_any_job(project, entry, message):
    import re

    import yaml

    from .conftest import ROOT

    stats = json.loads((ROOT / "data/suspension/stats/pred_phi04_ca0.3_0.4.json").read_text())
    (project.path / "xf0.25.json").write_text(json.dumps({**stats, "xf": 0.25}))
    mix = yaml.safe_load((ROOT / "workflow/config/prediction.yaml").read_text())["mixtures"]
    over = project.write_config("bad.yaml", {"mixtures": {**mix, "b": entry}})
    r = project.snakemake("-n", "results/fig7.pdf", "--configfile", over, check=False)
    assert r.returncode != 0 and re.search(message, r.stdout + r.stderr), (r.stdout + r.stderr)[-2000:]
