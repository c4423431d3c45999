"""workflow/scripts/suspension_fold.py (suspension.on_fold): a run that a fold ended ends there,
its later segments run nothing, and the statistics and captions name it."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
HELPER = ROOT / "workflow" / "scripts" / "suspension_fold.py"
FOLD = ("step 7555 (t = 314.9, dt = 0.0441): capsule 3 has inverted (folded) elements (a time-step "
        "instability, or membrane buckling under compression at high Ca that the mesh cannot resolve)")


def _helper(*args):
    return subprocess.run([sys.executable, str(HELPER), *map(str, args)], capture_output=True, text=True)


def _summary(run, **kw):
    run.mkdir(parents=True, exist_ok=True)
    (run / "summary.json").write_text(json.dumps({"status": "failed", "strain": 314.8, "failure": FOLD, **kw}))


def test_end_writes_the_marker_only_for_a_fold_with_end_run(tmp_path):
    run, marker = tmp_path / "run", tmp_path / "upto400.json"
    _summary(run)
    assert _helper("end", run, marker, "stop").returncode == 1 and not marker.exists()
    r = _helper("end", run, marker, "end_run")
    assert r.returncode == 0 and "ended by a fold at strain 314.8" in r.stdout
    m = json.loads(marker.read_text())
    assert m["ended_by_fold"] is True and m["status"] == "failed" and m["strain"] == 314.8
    assert _helper("ended", marker).returncode == 0
    marker.unlink()
    _summary(run, failure="strain 12: capsules 1 and 2 came within 0.01 (limit 0.02)")
    assert _helper("end", run, marker, "end_run").returncode == 1 and not marker.exists()
    _summary(run, status="stopped")
    assert _helper("end", run, marker, "end_run").returncode == 1
    assert _helper("end", tmp_path / "none", marker, "end_run").returncode == 1   # a job that died
    assert _helper("end", run, marker, "maybe").returncode == 2
    (tmp_path / "fine.json").write_text(json.dumps({"status": "finished"}))
    assert _helper("ended", tmp_path / "fine.json").returncode == 1
    assert _helper("ended", tmp_path / "missing.json").returncode == 1


def test_statistics_and_caption_name_a_run_a_fold_ended(tmp_path):
    from hmc import suspension_runs as sruns
    from margio.tables import slit_width

    sys.path.insert(0, str(ROOT / "workflow" / "scripts"))
    import _figs

    H = slit_width(0.197)
    rng = np.random.default_rng(3)
    sp = np.array([0, 1, 0, 1])
    runs = []
    for seed, end in ((1, 300.0), (2, 295.0)):
        t = np.arange(0.0, end + 0.25, 0.5)
        y = rng.uniform(1.0, H - 1.0, (t.size, 4))
        d = tmp_path / f"s{seed}"
        d.mkdir()
        rows = ["strain,capsule,species,x,y,z,D"] + [f"{tk},{c},{sp[c]},0.0,{float(y[k, c])!r},0.0,0.01"
                                                      for k, tk in enumerate(t) for c in range(4)]
        (d / "series.csv").write_text("\n".join(rows) + "\n")
        cfg = dict(ca=[0.2, 0.5], xf=0.5, phi=0.12, n=4, confinement=0.197, nsub=2, bending=0.0,
                   repulsion=[0.25, 1.0], seed=seed)
        status = {"status": "finished"} if seed == 1 else {"status": "failed", "failure": FOLD}
        (d / "summary.json").write_text(json.dumps({**cfg, **status, "strain": end}))
        runs.append(str(d))
    st = sruns.suspension_statistics(runs, H, n_bins=4)
    assert [p["status"] for p in st["provenance"]] == ["finished", "failed: fold"]
    st.update(system="phi12")
    note = _figs.bi_note([st], 2)
    assert "2 runs to strain 300/295, seed 2 ended by a fold at 295," in note
    assert "seed 1 ended" not in note
    # a point of runs from several starts names the run that ended by its start and seed
    several = dict(st, start=["random", "stratified"],
                   provenance=[dict(p, start=start) for p, start in zip(st["provenance"], ["random", "stratified"])])
    assert "stratified seed 2 ended by a fold at 295," in _figs.bi_note([several], 2)
