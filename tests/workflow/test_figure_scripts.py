"""The workflow's glue scripts run in-process on hand-made JSONs (no Snakemake): the HMC point
keeps its replicas' quality flags, the figures draw an unreliable point open and write the flags
and the master equation's grid error to their CSV, n̂ is drawn as the JSONs carry it (the paper's
n/n0), and check_outputs.py refuses a run with an unreliable point unless the preset allows it."""
from __future__ import annotations

import copy
import csv
import importlib.util
import json
import runpy
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import yaml

from .conftest import ROOT, load_preset
from hmc.model import present_species
from hmc import synthetic as syn

SCRIPTS = ROOT / "workflow" / "scripts"
H = 2 / 0.197
HEADER = ["panel", "quantity", "method", "system", "case", "species", "xf", "x_name", "x", "value", "err", "reliable",
          "burn_in_fraction"]


@pytest.fixture
def scripts(monkeypatch):
    """workflow/scripts importable; the jobs' stderr redirection and thread caps kept out of pytest.

    numba refuses to compile once its environment asks for another thread count than its
    running threads have (as they do after any earlier test of the session ran a kernel), so
    its count is kept and the scripts' own cap is not applied in this process."""
    import numba

    monkeypatch.syspath_prepend(str(SCRIPTS))
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        monkeypatch.setenv(var, "1")
    monkeypatch.setenv("NUMBA_NUM_THREADS", str(numba.config.NUMBA_NUM_THREADS))
    import _wf

    monkeypatch.setattr(_wf.Log, "redirect_stderr", lambda self: self)
    monkeypatch.setattr(_wf, "limit_threads", lambda n: None)
    return SCRIPTS


class _Output(list):
    def __init__(self, items=(), **named):
        super().__init__(items or named.values())
        self.__dict__.update(named)


def _notes(out, g):
    """The figure's notes file, unwrapped; and the caption under the figure checked to be short
    (at most three lines) and to name that file where there are notes."""
    text = " ".join(Path(out.notes).read_text().split())
    caption = [line for t in g["fig"].texts if t is not g["fig"]._suptitle for line in t.get_text().split("\n")]
    assert len(caption) <= 3, caption
    if text != "no notes":
        assert " ".join(caption).endswith(f"Details: {Path(out.notes).name}."), caption
    return text


def _run(name, **sm):
    return runpy.run_path(str(SCRIPTS / name), init_globals={"snakemake": SimpleNamespace(**sm)})


def _uniform(n):
    return [H / (H - 2.0)] * n


def _hmc_point(species, reliable=True, burn=0.1, dhat=0.5, bins=10):
    y = list(np.linspace(1, H - 1, 2 * bins + 1)[1::2])
    return {"model": "hmc", "species": species, "H": H, "dhat": {a: dhat + 0.1 * q for q, a in enumerate(species)},
            "dhat_err": {a: 0.01 for a in species},
            "nhat": {"y": y, **{a: _uniform(bins) for a in species}, **{a + "_err": [0.02] * bins for a in species}},
            "error_reliable": reliable, "burn_in_fraction": burn}


def _master(species, grid_err=None, cells=16):
    d = {"model": "master", "species": species, "H": H, "dhat": {a: 0.48 + 0.1 * q for q, a in enumerate(species)},
         "nhat": {"y": list(np.linspace(1, H - 1, 2 * cells + 1)[1::2]), **{a: _uniform(cells) for a in species}}}
    if grid_err is not None:
        d["dhat_grid_err"] = {a: grid_err for a in species}
    return d


def _species(xf):
    return ["s"] if xf == 0 else ["f"] if xf == 1 else ["s", "f"]


def test_hmc_point_keeps_the_replicas_flags_and_nhat(scripts, tmp_path, syn_tables_dir):
    """The combined point carries error_reliable (false if any replica is), the
    unreliable replicas and the largest burn-in fraction; n̂ is combined without renormalising."""
    from hmc import sampler
    from hmc import tables as tb
    from hmc.model import suspension

    m = suspension(tb.load_tables(syn_tables_dir, 0.197), 0.5, 0.23)
    reps = []
    for r, (ok, burn) in enumerate(((True, 0.1), (False, 0.3))):
        d = sampler.run(m, 0.026, 20, strain=400, seed=r + 1, obs_every=2.0, n_bins=10)
        d["error_reliable"], d["burn_in"]["max_fraction"], d["replica"] = ok, burn, r
        p = tmp_path / f"r{r}.json"
        p.write_text(json.dumps(d))
        reps.append(str(p))
    w = SimpleNamespace(system="phi04", case="A", xf="0.5")
    for inputs, reliable, bad, burn in ((reps, False, [1], 0.3), (reps[:1], True, [], 0.1)):
        out = tmp_path / "point.json"
        _run("hmc_point.py", input=inputs, output=[str(out)], log=[str(tmp_path / "p.log")], threads=1, wildcards=w)
        p = json.loads(out.read_text())
        assert p["error_reliable"] is reliable and p["unreliable_replicas"] == bad
        assert p["burn_in_fraction"] == pytest.approx(burn)
        for a in ("s", "f"):
            assert np.mean(p["nhat"][a]) == pytest.approx(H / (H - 2.0))  # n/n0, as the replicas carry it
        assert ("not reliable" in (tmp_path / "p.log").read_text()) is not reliable


@pytest.fixture
def syn_tables_dir(tmp_path_factory):
    return syn.synthetic_tables(tmp_path_factory.mktemp("syn"))


def _fig2_inputs(tmp_path, unreliable=("phi04", 0.5), grid_err={"phi04": 2e-4}):
    meta = dict(preset="smoke", confinement=0.197, species={"s": {"ca": 0.2, "label": "stiff"},
                                                             "f": {"ca": 0.5, "label": "floppy"}},
                systems={"phi04": {"n0": 0.026, "xi": 0.23, "phi_v": 0.04}, "phi12": {"n0": 0.093, "xi": 0.63,
                                                                                    "phi_v": 0.12}},
                fig2={"systems": ["phi04", "phi12"], "nhat_system": "phi04", "nhat_xf": 0.5})
    records = []
    for system in ("phi04", "phi12"):
        for x in (0.0, 0.5, 1.0):
            bad = (system, x) == unreliable
            h = _hmc_point(_species(x), reliable=not bad, burn=0.4 if bad else 0.05)
            mm = _master(_species(x), grid_err.get(system))
            rec = dict(system=system, case="A", xf=x, hmc=str(tmp_path / f"h_{system}_{x}.json"),
                       master=str(tmp_path / f"m_{system}_{x}.json"))
            Path(rec["hmc"]).write_text(json.dumps(h))
            Path(rec["master"]).write_text(json.dumps(mm))
            records.append(rec)
    return meta, records


def _fig2(meta, records, out, tmp_path, bi=(), tables_nsub=2, calib=None, tables=None):
    """Run fig2.py; ``bi``: (system, xf, stats JSON dict) of the B points; ``calib``: {system:
    calibration JSON dict} drawn with the master equation on the ``tables`` folder."""
    recs, files = [], []
    for system, x, b in bi:
        f = tmp_path / f"bi_{system}_{x}.json"
        f.write_text(json.dumps(b))
        recs.append(dict(system=system, xf=x, stats=str(f)))
        files.append(str(f))
    cfiles = []
    for system, c in (calib or {}).items():
        cfiles.append(str(tmp_path / f"cal_{system}.json"))
        Path(cfiles[-1]).write_text(json.dumps(c))
    tfiles = [str(Path(tables) / "migration_s.csv")] if tables else []
    return _run("fig2.py", params=SimpleNamespace(meta=meta, records=records, bi=recs, tables_nsub=tables_nsub,
                                                  calibrated=list(calib or {}), cells=64),
                input=_Output(bi=files, calibration=cfiles, tables=tfiles), output=out,
                log=[str(tmp_path / "fig2.log")])


def _bi_stats(xf, reliable, nsub=2):
    sp = _species(xf)
    return {"method": "BI", "system": "phi12", "xf": xf, "n": 24, "nsub": nsub, "seeds": 1, "species": sp,
            "phi": 0.12, "confinement": 0.197, "aspect": 1.0, "start": "stratified" if xf else "random",
            "strain": [300.0], "burn_strain": [60.0], "window_over_tau": [50.0 if reliable else 7.0],
            "error_reliable": reliable, "dhat": {a: 0.33 + 0.05 * q for q, a in enumerate(sp)},
            "dhat_err": {a: 0.004 for a in sp}}


def test_fig2_draws_the_b_points_with_their_flags_and_how_they_were_made(scripts, tmp_path):
    """The B statistics are squares in their system's panel (open where unreliable), CSV rows of
    method BI with flag and burn-in fraction, and the note says N, nsub, strain and a mesh that
    differs from the tables'."""
    meta, records = _fig2_inputs(tmp_path, unreliable=None)
    out = _Output(pdf=str(tmp_path / "fig2.pdf"), csv=str(tmp_path / "fig2.csv"), notes=str(tmp_path / "fig2.notes.txt"))
    bi = [("phi12", "0", _bi_stats(0.0, True)), ("phi12", "0.5", _bi_stats(0.5, False))]
    g = _fig2(meta, records, out, tmp_path, bi=bi, tables_nsub=3)
    with open(out.csv, newline="") as fh:
        rows = [r for r in csv.DictReader(fh) if r["method"] == "BI"]
    got = {(r["system"], r["xf"], r["species"]): (float(r["value"]), float(r["err"]), r["reliable"]) for r in rows}
    assert got == {("phi12", "0", "s"): (0.33, 0.004, "true"), ("phi12", "0.5", "s"): (0.33, 0.004, "false"),
                   ("phi12", "0.5", "f"): (0.38, 0.004, "false")}
    assert {float(r["burn_in_fraction"]) for r in rows} == {0.2}
    squares = [c.lines[0] for c in g["axes"][0, 1].containers if c.lines[0].get_marker() == "s"]
    assert sorted(x for ln in squares for x in ln.get_xdata()) == [0.0, 0.5, 0.5]
    assert sorted(x for ln in squares if ln.get_markerfacecolor() == "white" for x in ln.get_xdata()) == [0.5, 0.5]
    assert not [c for c in g["axes"][0, 0].containers if c.lines[0].get_marker() == "s"]  # phi04: no B
    note = _notes(out, g)
    assert "N = 24, nsub 2" in note and "to strain 300" in note
    caption = " ".join(t.get_text() for t in g["fig"].texts if t is not g["fig"]._suptitle).replace("\n", " ")
    # N, the box (24 capsules at φ_v 0.12 in H = 10.15a: 9.1a square), the starts, runs and strain
    assert "N = 24 in a box 9.1$a$ $\\times$ 9.1$a$ ($\\phi_v$ 0.12)" in caption, caption
    assert "start random/stratified, 1 run a point to strain 300" in caption, caption
    assert "Not like with like: B at nsub 2, the model's tables at nsub 3" in note
    g = _fig2(meta, records, out, tmp_path, bi=bi, tables_nsub=2)
    assert "like with like" not in _notes(out, g)
    bi[1][2]["start"] = ["inverted", "stratified"]  # a point of runs from several starts
    g = _fig2(meta, records, out, tmp_path, bi=bi, tables_nsub=2)
    caption = " ".join(t.get_text() for t in g["fig"].texts if t is not g["fig"]._suptitle).replace("\n", " ")
    assert "start inverted/random/stratified, 1 run a point" in caption, caption


def test_fig2_draws_the_calibrated_model_and_tests_it_where_it_was_not_fitted(scripts, tmp_path,
                                                                              syn_tables_dir):
    """With a system's calibration, fig2 draws the master equation at the calibrated n0 and xi
    (dotted, CSV master_calibrated: the model's own d-hat), and the note gives each B point at
    an X_f outside the fit its distance from that curve in B errors (here +2.0 by construction);
    the fitted X_f are not listed as tests."""
    from hmc import calibrate as cal
    from hmc import tables as tb

    meta, records = _fig2_inputs(tmp_path, unreliable=None)
    out = _Output(pdf=str(tmp_path / "fig2.pdf"), csv=str(tmp_path / "fig2.csv"), notes=str(tmp_path / "fig2.notes.txt"))
    T = tb.load_tables(syn_tables_dir, 0.197)
    c = {"method": "two_step", "n0": {"n0": 0.09, "n0_err": 0.001}, "fit_xf": [0.0, 0.5],
         "xi": {"xi": 0.4, "xi_err": 0.05, "chi2": 1.5, "on_bound": False}}
    b1 = _bi_stats(1.0, True)
    b1["dhat"]["f"] = cal.model_dhat(T, 1.0, 0.4, 0.09, 64)["f"] + 2 * b1["dhat_err"]["f"]
    bi = [("phi12", "0", _bi_stats(0.0, True)), ("phi12", "0.5", _bi_stats(0.5, True)), ("phi12", "1", b1)]
    g = _fig2(meta, records, out, tmp_path, bi=bi, calib={"phi12": c}, tables=syn_tables_dir)
    with open(out.csv, newline="") as fh:
        rows = [r for r in csv.DictReader(fh) if r["method"] == "master_calibrated"]
    assert {(r["system"], r["xf"], r["species"]) for r in rows} == {
        ("phi12", "0", "s"), ("phi12", "0.5", "s"), ("phi12", "0.5", "f"), ("phi12", "1", "f")}
    want = cal.model_dhat(T, 0.5, 0.4, 0.09, 64)
    assert {r["species"]: float(r["value"]) for r in rows if r["xf"] == "0.5"} == pytest.approx(want, rel=1e-9)
    dotted = [ln for ln in g["axes"][0, 1].get_lines() if ln.get_linestyle() == ":"]
    assert len(dotted) == 2 and not [ln for ln in g["axes"][0, 0].get_lines() if ln.get_linestyle() == ":"]
    note = _notes(out, g)
    assert "calibrated to the B points (two-step fit to $X_f$ = 0, 0.5)" in note
    assert "$X_f$ 1 f +2.0" in note and "$X_f$ 0.5" not in note.split("not fitted")[1]


def test_fig2_draws_an_unreliable_point_open_and_writes_its_flags(scripts, tmp_path):
    """The point flagged error_reliable false is drawn open (unfilled marker) and named
    in the note; the CSV has its flag and burn-in fraction, and the master grid error where known."""
    meta, records = _fig2_inputs(tmp_path)
    out = _Output(pdf=str(tmp_path / "fig2.pdf"), csv=str(tmp_path / "fig2.csv"), notes=str(tmp_path / "fig2.notes.txt"))
    g = _fig2(meta, records, out, tmp_path)
    with open(out.csv, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == HEADER
    hmc = [r for r in rows if r["method"] == "HMC" and r["quantity"] == "dhat"]
    assert {(r["system"], r["xf"]) for r in hmc if r["reliable"] == "false"} == {("phi04", "0.5")}
    assert all(r["reliable"] == "true" for r in hmc if (r["system"], r["xf"]) != ("phi04", "0.5"))
    assert {float(r["burn_in_fraction"]) for r in hmc if r["reliable"] == "false"} == {0.4}
    nh = [r for r in rows if r["method"] == "HMC" and r["quantity"] == "nhat"]
    assert nh and all(r["reliable"] == "false" for r in nh)  # the n̂ panels show the same point
    master = [r for r in rows if r["method"] == "master" and r["quantity"] == "dhat"]
    assert {float(r["err"]) for r in master if r["system"] == "phi04"} == {2e-4}
    assert {r["err"] for r in master if r["system"] == "phi12"} == {""}  # no grid error in that JSON
    # drawn open: the unreliable point is its own errorbar set with an unfilled marker
    ax = g["axes"][0, 0]
    open_, filled = [], []
    for c in ax.containers:
        line = c.lines[0]
        (open_ if line.get_markerfacecolor() in ("white", (1.0, 1.0, 1.0, 1.0)) else filled).append(line)
    assert [list(line.get_xdata()) for line in open_] == [[0.5], [0.5]]  # stiff and floppy at X_f = 0.5
    assert all(0.5 not in list(line.get_xdata()) for line in filled)
    assert all(c.lines[0].get_markerfacecolor() != "white" for c in g["axes"][0, 1].containers)  # phi12
    note = _notes(out, g)
    assert "phi04 case A: $X_f$ = 0.5 (40 %)" in note and "phi12" not in note


def test_fig2_marks_a_master_point_whose_symmetric_state_was_unstable(scripts, tmp_path):
    """A master JSON with symmetry_broken true is drawn with a cross, named in the note, and
    its CSV rows say so (``reliable`` = symmetry_broken) with the symmetric state's d̂ beside."""
    meta, records = _fig2_inputs(tmp_path, unreliable=None)
    rec = next(r for r in records if (r["system"], r["xf"]) == ("phi12", 0.5))
    m = json.loads(Path(rec["master"]).read_text())
    sym = {a: v + 0.01 for a, v in m["dhat"].items()}
    m.update(symmetry_broken=True, symmetric={"dhat": sym, "stable": False, "max_eig": 3e-7})
    Path(rec["master"]).write_text(json.dumps(m))
    out = _Output(pdf=str(tmp_path / "fig2.pdf"), csv=str(tmp_path / "fig2.csv"), notes=str(tmp_path / "fig2.notes.txt"))
    g = _fig2(meta, records, out, tmp_path)
    with open(out.csv, newline="") as fh:
        rows = list(csv.DictReader(fh))
    master = [r for r in rows if r["method"] == "master" and r["quantity"] == "dhat"]
    flagged = {(r["system"], r["xf"], r["species"]) for r in master if r["reliable"] == "symmetry_broken"}
    assert flagged == {("phi12", "0.5", "s"), ("phi12", "0.5", "f")}
    assert all(r["reliable"] == "" for r in master if (r["system"], r["xf"]) != ("phi12", "0.5"))
    symrows = {r["species"]: float(r["value"]) for r in rows if r["method"] == "master_symmetric"}
    assert symrows == pytest.approx(sym)
    crosses = [ln for ln in g["axes"][0, 1].lines if ln.get_marker() == "x"]
    assert sorted(x for ln in crosses for x in ln.get_xdata()) == [0.5, 0.5]
    assert not [ln for ln in g["axes"][0, 0].lines if ln.get_marker() == "x"]
    note = _notes(out, g)
    assert "symmetric steady state is unstable" in note and "phi12 $X_f$ = 0.5" in note


def test_fig2_with_reliable_points_has_no_open_marker_and_no_note(scripts, tmp_path):
    meta, records = _fig2_inputs(tmp_path, unreliable=None)
    out = _Output(pdf=str(tmp_path / "fig2.pdf"), csv=str(tmp_path / "fig2.csv"), notes=str(tmp_path / "fig2.notes.txt"))
    g = _fig2(meta, records, out, tmp_path)
    for ax in g["axes"].flat:
        assert all(c.lines[0].get_markerfacecolor() != "white" for c in ax.containers)
    assert not [t for t in g["fig"].texts if "Open markers" in t.get_text()]
    assert "Open markers" not in _notes(out, g)


def test_figures_refuse_an_nhat_that_is_not_n_over_n0(scripts, tmp_path):
    """The figures draw n̂ as the JSONs carry it; one renormalised to mean 1 over the
    accessible region (the old convention) stops the figure, naming the file."""
    import _figs

    good = _master(["s", "f"])
    _figs.check_nhat(good, "m.json")
    old = copy.deepcopy(good)
    old["nhat"]["f"] = [1.0] * len(old["nhat"]["f"])
    with pytest.raises(ValueError, match=r"m\.json: n-hat of f has mean 1 "):
        _figs.check_nhat(old, "m.json")


# ---- check_outputs.py ----

def _check_outputs():
    spec = importlib.util.spec_from_file_location("check_outputs", SCRIPTS / "check_outputs.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _fake_results(res: Path, cfg: dict, unreliable=()):
    """Figures, figure CSVs and HMC point JSONs that pass every other check of check_outputs.py."""
    fmt = _check_outputs().fmt
    res.mkdir(parents=True, exist_ok=True)
    rows = {n: [] for n in (1, 2, 3, 4)}

    def add(n, quantity, method, system, case, species, xf, flags):
        for k in range(3):
            rows[n].append(["a", quantity, method, system, case, species, xf, "x", str(k), str(0.1 * k + 0.3),
                            "0.01" if method == "HMC" else ""] + flags)

    hmc_flags = ["true", "0.1"]
    for sp in ("s", "f"):
        add(1, "vm", "bie", "", "", sp, "", ["", ""])
    for p in ("ss", "ff", "sf", "fs"):
        add(1, "Delta", "bie", "", "", p, "", ["", ""])
    f = cfg["figures"]
    for sp in ("s", "f"):
        for m in ("HMC", "master"):
            fl = hmc_flags if m == "HMC" else ["", ""]
            for system in f["fig2"]["systems"]:
                add(2, "dhat", m, system, "A", sp, "0.5", fl)
            add(2, "nhat", m, f["fig2"]["nhat_system"], "A", sp, fmt(f["fig2"]["nhat_xf"]), fl)
            for case in ("A", "B", "C"):
                for x in f["fig3"]["xf"]:
                    add(3, "nhat", m, f["fig3"]["system"], case, sp, fmt(x), fl)
                add(4, "delta_dhat", m, f["fig4"]["system"], case, sp, "0.5", fl)
        if f["fig2"].get("bi"):  # the B points fig2 draws
            for system in f["fig2"]["systems"]:
                for x in cfg["suspension"]["runs"].get(system, []):
                    if sp in present_species(float(x)):
                        add(2, "dhat", "BI", system, "", sp, fmt(x), ["", ""])
    for n, rr in rows.items():
        (res / f"fig{n}.pdf").write_bytes(b"%PDF-" + b"x" * 6000)
        with open(res / f"fig{n}.csv", "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(HEADER)
            w.writerows(rr)
    (res / "fig1_collision.png").write_bytes(b"p" * 3000)
    for system, s in cfg["systems"].items():
        for case in s["cases"]:
            for x in cfg["xf"]:
                bad = (system, case, float(x)) in unreliable
                p = res / "hmc" / system / case / f"xf{fmt(x)}.json"
                p.parent.mkdir(parents=True, exist_ok=True)
                p.write_text(json.dumps({"error_reliable": not bad, "burn_in_fraction": 0.5 if bad else 0.02,
                                         "unreliable_replicas": [1] if bad else []}))


@pytest.mark.parametrize("allow", [False, True])
def test_check_outputs_names_an_unreliable_point_and_fails_unless_allowed(tmp_path, allow):
    """One HMC point flagged error_reliable false fails the check with one line naming it
    (system, case, X_f, file, burn-in); checks.allow_unreliable (smoke) turns it into a note."""
    co = _check_outputs()
    cfg = load_preset("smoke")
    res = tmp_path / "results"
    _fake_results(res, cfg)
    assert co.check(res, cfg) == []  # all reliable: nothing to report
    x = cfg["xf"][-2]  # a mixture close to pure floppy
    _fake_results(res, cfg, unreliable={("phi04", "B", x)})
    cfg["checks"]["allow_unreliable"] = allow
    notes = []
    bad = co.check(res, cfg, notes)
    lines = notes if allow else bad
    assert (bad == []) is allow and len(lines) == 1
    assert f"HMC point phi04 case B X_f = {x:g}" in lines[0] and f"xf{x:g}.json" in lines[0]
    assert "burn-in 50 %" in lines[0]
    cfgfile = tmp_path / "c.yaml"
    cfgfile.write_text(yaml.safe_dump(cfg))
    assert co.main(["--results", str(res), "--configfile", str(cfgfile)]) == (0 if allow else 1)


def test_check_outputs_of_the_main_command_checks_fig2_and_its_points(tmp_path):
    """--figures 2 (after `snakemake -c2 results/fig2.pdf`): fig2 alone, and only the HMC points it
    draws (case A of its systems); the other figures' absence and their points are not problems."""
    co = _check_outputs()
    cfg = load_preset("fast")
    res = tmp_path / "results"
    x = cfg["xf"][1]
    _fake_results(res, cfg, unreliable={("phi04", "B", x)})
    for n in (1, 3, 4):
        (res / f"fig{n}.pdf").unlink()
        (res / f"fig{n}.csv").unlink()
    assert co.check(res, cfg, figures=(2,)) == []
    everything = co.check(res, cfg)
    assert any("fig3.pdf: missing" in b for b in everything)
    assert any("phi04 case B" in b for b in everything)
    # a point fig2 draws is still checked
    _fake_results(res, cfg, unreliable={("phi12", "A", x)})
    bad = co.check(res, cfg, figures=(2,))
    assert len(bad) == 1 and f"HMC point phi12 case A X_f = {x:g}" in bad[0]
    (res / "fig2.csv").unlink()
    assert any("fig2.csv: missing" in b for b in co.check(res, cfg, figures=(2,)))
    cfgfile = tmp_path / "c.yaml"
    cfgfile.write_text(yaml.safe_dump(cfg))
    assert co.main(["--results", str(res), "--configfile", str(cfgfile), "--figures", "2"]) == 1


def test_check_outputs_refuses_old_csv_and_missing_flags(tmp_path):
    co = _check_outputs()
    cfg = load_preset("smoke")
    res = tmp_path / "results"
    _fake_results(res, cfg)
    # an HMC row without a reliable flag, and a point JSON without error_reliable
    t = (res / "fig3.csv").read_text().splitlines()
    i = next(k for k, line in enumerate(t) if ",HMC," in line)
    t[i] = t[i].replace(",true,", ",,")
    (res / "fig3.csv").write_text("\n".join(t) + "\n")
    (res / "hmc/phi12/A/xf0.5.json").write_text("{}")
    bad = co.check(res, cfg)
    assert any("fig3.csv: line" in b and "reliable" in b for b in bad), bad
    assert any("phi12/A/xf0.5.json" in b and "error_reliable" in b for b in bad), bad


def _fig34_inputs(tmp_path, system, sysm, edit=lambda case, x, h, m: None):
    """meta and records of fig3/fig4 for cases A, B, C at X_f 0, 0.01, 0.99, 1; ``edit`` may change
    each point's HMC (h) and master (m) JSON in place before it is written."""
    meta = dict(preset="smoke", confinement=0.197, species={"s": {"ca": 0.2, "label": "stiff"},
                                                             "f": {"ca": 0.5, "label": "floppy"}},
                systems={system: sysm}, fig3={"system": system, "xf": [0.01, 0.99]}, fig4={"system": system})
    records = []
    for case in ("A", "B", "C"):
        for x in (0.0, 0.01, 0.99, 1.0):
            rec = dict(system=system, case=case, xf=x, hmc=str(tmp_path / f"h{case}{x}.json"),
                       master=str(tmp_path / f"m{case}{x}.json"))
            h, m = _hmc_point(_species(x), dhat=0.4 + 0.1 * x), _master(_species(x), 1e-4)
            edit(case, x, h, m)
            Path(rec["hmc"]).write_text(json.dumps(h))
            Path(rec["master"]).write_text(json.dumps(m))
            records.append(rec)
    return meta, records


def test_fig3_fig4_flag_what_they_draw(scripts, tmp_path):
    """Δd̂ (fig4) is unreliable when its mixture or its pure-suspension point is; fig3
    flags only the points it draws, and its master rows carry no error."""
    def bad_pure_stiff_b(case, x, h, m):  # the pure stiff suspension of case B
        if (case, x) == ("B", 0.0):
            h.update(_hmc_point(_species(x), reliable=False, burn=0.3, dhat=0.4 + 0.1 * x))

    meta, records = _fig34_inputs(tmp_path, "phi04", {"n0": 0.026, "xi": 0.23, "phi_v": 0.04}, bad_pure_stiff_b)
    rows = {}
    for n in (3, 4):
        out = _Output(pdf=str(tmp_path / f"fig{n}.pdf"), csv=str(tmp_path / f"fig{n}.csv"))
        g = _run(f"fig{n}.py", params=SimpleNamespace(meta=meta, records=records), output=out,
                 log=[str(tmp_path / f"fig{n}.log")])
        with open(out.csv, newline="") as fh:
            rows[n] = list(csv.DictReader(fh))
        assert list(rows[n][0]) == HEADER
    hmc4 = [r for r in rows[4] if r["method"] == "HMC"]
    flagged = {(r["case"], r["species"]) for r in hmc4 if r["reliable"] == "false"}
    assert flagged == {("B", "s")}
    assert {float(r["burn_in_fraction"]) for r in hmc4 if r["reliable"] == "false"} == {0.3}
    m4 = [r for r in rows[4] if r["method"] == "master"]
    assert m4 and all(float(r["err"]) == pytest.approx(np.hypot(1e-4, 1e-4)) for r in m4)
    ax = g["axes"][0]  # fig4 (a): stiff; the case-B points are open, cases A and C filled
    open_labels = {c.get_label() for c in ax.containers if c.lines[0].get_markerfacecolor() == "white"}
    assert open_labels == {"case B, HMC, error unreliable"}
    assert all(r["reliable"] == "true" for r in rows[3] if r["method"] == "HMC")
    assert {r["err"] for r in rows[3] if r["method"] == "master"} == {""}


def test_fig3_fig4_mark_master_points_whose_symmetric_state_was_unstable(scripts, tmp_path):
    """Fig4's Δd̂ of a master point made from a symmetry-broken solution (mixture or pure)
    is drawn with a cross and flagged in the CSV; fig3's master profile says so in its legend/CSV."""
    def broken_a(case, x, h, m):
        if (case, x) == ("A", 0.01):
            m.update(symmetry_broken=True, symmetric={"dhat": m["dhat"], "stable": False})

    meta, records = _fig34_inputs(tmp_path, "phi12", {"n0": 0.093, "xi": 0.63, "phi_v": 0.12}, broken_a)
    rows, figs = {}, {}
    for n in (3, 4):
        out = _Output(pdf=str(tmp_path / f"fig{n}.pdf"), csv=str(tmp_path / f"fig{n}.csv"))
        figs[n] = _run(f"fig{n}.py", params=SimpleNamespace(meta=meta, records=records), output=out,
                       log=[str(tmp_path / f"fig{n}.log")])
        with open(out.csv, newline="") as fh:
            rows[n] = list(csv.DictReader(fh))
    m4 = [r for r in rows[4] if r["method"] == "master"]
    flagged = {(r["case"], r["species"], r["xf"]) for r in m4 if r["reliable"] == "symmetry_broken"}
    assert flagged == {("A", "s", "0.01"), ("A", "f", "0.01")}
    crosses = {ax_i: [ln for ln in ax.lines if ln.get_marker() == "x"]
               for ax_i, ax in enumerate(figs[4]["axes"])}
    assert all(len(c) == 1 and list(c[0].get_xdata()) == [0.01] for c in crosses.values())
    m3 = [r for r in rows[3] if r["method"] == "master"]
    assert {r["reliable"] for r in m3 if (r["case"], r["xf"]) == ("A", "0.01")} == {"symmetry_broken"}
    assert {r["reliable"] for r in m3 if (r["case"], r["xf"]) != ("A", "0.01")} == {""}
    labels = [ln.get_label() for ax in figs[3]["axes"].flat for ln in ax.lines]
    assert sum("symmetric state unstable" in lb for lb in labels) == 2   # stiff and floppy panels of case A


def _series(path, t, y, species):
    rows = ["strain,capsule,species,x,y,z,D"]
    for k, tt in enumerate(t):
        for c in range(y.shape[1]):
            rows.append(f"{tt},{c},{species[c]},0.0,{y[k, c]},0.0,0.01")
    path.mkdir(parents=True, exist_ok=True)
    (path / "series.csv").write_text("\n".join(rows) + "\n")


def test_fig5_bi_against_the_model_from_the_same_start(scripts, tmp_path, syn_tables_dir):
    """Two seeds at X_f 0.5 (mean ± error over seeds), one at X_f 0 (no error); the model starts
    where the runs start (d̂ within 0.01 of theirs at strain 0) and conserves its mass."""
    rng = np.random.default_rng(1)
    t = np.arange(0, 10.5, 0.5)
    runs = {"0.5": [], "0": []}
    for xf, seeds, sp in (("0.5", 2, [0, 1] * 6), ("0", 1, [0] * 12)):
        for s in range(seeds):
            y0 = rng.uniform(1.1, H - 1.1, 12)
            y = y0[None, :] + 0.02 * t[:, None] * np.sign(H / 2 - y0)[None, :]
            d = tmp_path / f"xf{xf}_s{s}"
            _series(d, t, y, sp)
            runs[xf].append(str(d))
    meta = copy.deepcopy(load_preset("smoke"))
    meta = {"preset": "smoke", "confinement": 0.197, "species": meta["species"],
            "systems": meta["systems"]}
    cal = tmp_path / "calibration.json"   # the calibration beside the preset's n0 0.093, xi 0.63
    cal.write_text(json.dumps({"n0": {"n0": 0.3}, "xi": {"xi": 0.2}}))
    out = _Output(pdf=str(tmp_path / "fig5.pdf"), csv=str(tmp_path / "fig5.csv"))
    _run("fig5.py", params=SimpleNamespace(meta=meta, runs=runs, system="phi12", cells=64,
                                           tables=str(syn_tables_dir)),
         input=SimpleNamespace(calibration=[], extra_calibration=[str(cal)]), output=out,
         log=[str(tmp_path / "fig5.log")], threads=1)
    with open(out.csv, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == HEADER
    bi = [r for r in rows if r["method"] == "BI"]
    me = [r for r in rows if r["method"] == "master_transient"]
    assert {(r["xf"], r["species"]) for r in bi} == {("0.5", "s"), ("0.5", "f"), ("0", "s")}
    assert all(r["err"] != "" for r in bi if r["xf"] == "0.5")
    assert all(r["err"] == "" for r in bi if r["xf"] == "0")
    for key in {(r["xf"], r["species"]) for r in bi}:
        b0 = [float(r["value"]) for r in bi if (r["xf"], r["species"]) == key and float(r["x"]) == 0]
        m0 = [float(r["value"]) for r in me if (r["xf"], r["species"]) == key and float(r["x"]) == 0]
        assert abs(b0[0] - m0[0]) < 0.005, (key, b0, m0)
    cm = [r for r in rows if r["method"] == "master_transient_calibrated"]
    assert {(r["xf"], r["species"]) for r in cm} == {(r["xf"], r["species"]) for r in me}
    start = {(r["xf"], r["species"], r["x"]): float(r["value"]) for r in me}
    for r in cm:  # the same start, then another n0 and xi: another path
        if float(r["x"]) == 0:
            assert float(r["value"]) == pytest.approx(start[(r["xf"], r["species"], r["x"])], abs=1e-12)
    assert max(abs(float(r["value"]) - start[(r["xf"], r["species"], r["x"])]) for r in cm) > 1e-3
    assert Path(out.pdf).stat().st_size > 1000


def _fig7(tmp_path, reliable):
    mix = {"species": {"r": {"ca": 0.5, "radius": 1.0, "label": "red cells"},
                       "p": {"ca": 0.05, "radius": 0.5, "label": "platelets"}},
           "n0": 0.026, "xi": 0.23, "b": {"x": {"stats": "b.json", "species": ["p", "r"]}}}
    b = {"ca": [0.05, 0.5], "xf": 0.8, "radii": {"s": 0.5, "f": 1.0}, "n": 20, "phi": 0.04, "seeds": 1,
         "strain": [400.0], "dhat": {"s": 0.45, "f": 0.23}, "dhat_err": {"s": 0.02, "f": 0.01},
         "error_reliable": reliable}
    paths = {}
    for name, d in (("b", b), ("m", {"dhat": {"p": 0.14, "r": 0.24}}), ("m1", {"dhat": {"p": 0.70, "r": 0.25}})):
        paths[name] = tmp_path / f"{name}.json"
        paths[name].write_text(json.dumps(d))
    out = _Output(pdf=str(tmp_path / "fig7.pdf"), csv=str(tmp_path / "fig7.csv"), notes=str(tmp_path / "n.txt"))
    g = _run("fig7.py", input=SimpleNamespace(master=[str(paths["m"])], compare=[str(paths["m1"])],
                                              stats=[str(paths["b"])]),
             output=out, log=[str(tmp_path / "fig7.log")],
             params=SimpleNamespace(mixtures=mix, points=["x"], fractions={"x": {"p": 0.2, "r": 0.8}},
                                    xi_compare=["1"], preset="smoke", confinement=0.197))
    return out, g


@pytest.mark.parametrize("reliable", [True, False])
def test_fig7_pulls_the_b_run_against_the_model_at_each_xi(scripts, tmp_path, reliable):
    out, g = _fig7(tmp_path, reliable)
    rows = list(csv.DictReader(open(out.csv)))
    pull = {(r["quantity"], r["species"]): float(r["value"]) for r in rows if r["quantity"].startswith("pull")}
    assert pull[("pull_xi0.23", "p")] == pytest.approx((0.45 - 0.14) / 0.02)
    assert pull[("pull_xi1", "r")] == pytest.approx((0.23 - 0.25) / 0.01)
    b = [r for r in rows if r["method"] == "BI" and r["quantity"] == "dhat"]
    assert {r["species"]: float(r["err"]) for r in b} == {"p": 0.02, "r": 0.01}
    assert all(r["reliable"] == ("true" if reliable else "false") for r in b)
    notes = _notes(out, g)
    assert "p B 0.450 ± 0.020, model 0.140 (ξ 0.23, pull +15.5), 0.700 (ξ 1, pull -12.5)" in notes
    assert ("slow-mode error flagged" in notes) is not reliable


def _fig6(tmp_path):
    """Two points of a platelet mixture (X_p 0.1 and 0.2), the master equation at xi and at one
    xi_compare, HMC at the profile (X_p 0.2)."""
    mix = {"species": {"r": {"ca": 0.5, "radius": 1.0, "label": "red cells"},
                       "p": {"ca": 0.05, "radius": 0.5, "label": "platelets"}},
           "vary": "p", "profile": "x2", "n0": 0.026, "xi": 0.23}
    y = [1.0, 3.0, 5.0]

    def master(xp, dp, dr):
        return {"species": ["p", "r"], "fractions": {"p": xp, "r": 1 - xp}, "dhat": {"p": dp, "r": dr},
                "nhat_binned": {"y": y, "p": [1.2, 1.0, 0.8], "r": [0.9, 1.1, 1.0]}}

    docs = {"m1": master(0.1, 0.30, 0.24), "m2": master(0.2, 0.32, 0.25),
            "c1": master(0.1, 0.60, 0.22), "c2": master(0.2, 0.62, 0.23),
            "h": {"species": ["p", "r"], "fractions": {"p": 0.2, "r": 0.8}, "error_reliable": True,
                  "burn_in": {"max_fraction": 0.1}, "dhat": {"p": 0.31, "r": 0.26}, "dhat_err": {"p": 0.01, "r": 0.004},
                  "nhat": {"y": y, "p": [1.1, 1.0, 0.9], "p_err": [0.1] * 3, "r": [1.0] * 3, "r_err": [0.05] * 3}}}
    paths = {}
    for name, d in docs.items():
        paths[name] = str(tmp_path / f"{name}.json")
        Path(paths[name]).write_text(json.dumps(d))
    out = _Output(pdf=str(tmp_path / "fig6.pdf"), csv=str(tmp_path / "fig6.csv"), notes=str(tmp_path / "n6.txt"))
    g = _run("fig6.py", input=SimpleNamespace(master=[paths["m1"], paths["m2"]], compare=[paths["c1"], paths["c2"]],
                                              hmc=paths["h"]),
             output=out, log=[str(tmp_path / "fig6.log")],
             params=SimpleNamespace(mixtures=mix, points=["x1", "x2"], xi_compare=["1"], preset="smoke",
                                    confinement=0.197))
    return out, g


def test_fig6_draws_each_species_against_its_uniform_dhat(scripts, tmp_path):
    """Per species and point the master equation's d̂ at ξ and at ξ_compare, the HMC point at the
    profile, and the uniform d̂ = 1/2 − r/H of its radius at every point; the caption's excess
    over the uniform value is HMC's d̂ minus it."""
    out, g = _fig6(tmp_path)
    rows = list(csv.DictReader(open(out.csv)))
    got = {(r["quantity"], r["method"], r["species"], float(r["x"])): float(r["value"]) for r in rows
           if r["panel"] == "b"}
    H = 2 / 0.197
    assert got[("dhat", "master", "p", 0.2)] == 0.32 and got[("dhat_xi1", "master", "p", 0.1)] == 0.60
    assert got[("dhat", "HMC", "r", 0.2)] == 0.26
    for s, r in (("p", 0.5), ("r", 1.0)):
        assert [got[("dhat_uniform", "uniform", s, x)] for x in (0.1, 0.2)] == [pytest.approx(0.5 - r / H)] * 2
    dotted = sorted(round(ln.get_ydata()[0], 9) for ln in g["fig"].axes[1].get_lines() if ln.get_linestyle() == ":")
    assert dotted == sorted(round(0.5 - r / H, 9) for r in (0.5, 1.0))
    _notes(out, g)
    caption = " ".join(t.get_text() for t in g["fig"].texts if t is not g["fig"]._suptitle).replace("\n", " ")
    assert f"p {0.31 - (0.5 - 0.5 / H):+.3f} ± 0.01" in caption and f"r {0.26 - (0.5 - 1 / H):+.3f} ± 0.004" in caption
