"""Long runs killed with SIGKILL and resumed: what a kill (a lost node, an out-of-memory kill, a
power cut) leaves must carry the run on to the result of one never stopped.

A suspension and a collision run through the CLI are killed at random moments (seeded draws
over the uninterrupted run's wall time: start-up, steps, records, checkpoint writes), each
time continued as the workflow does (``--resume`` where a checkpoint exists, else afresh),
until a session finishes; chains of such sessions are repeated until the kills asked for are made.  After every kill the checkpoint present is intact; at the end the
result equals the uninterrupted run's (the collision's bit for bit, the suspension's series and
state to the documented 1e-10), with no series row missing or repeated.  A kill inside a
checkpoint write, and a disk that fills during one, keep the previous checkpoint.
"""
from __future__ import annotations

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from margio.files import read_checkpoint, temporaries

ROOT = Path(__file__).resolve().parents[2]
ENV = dict(os.environ, NUMBA_NUM_THREADS="1")

SUSPENSION = ["suspension", "--ca", "0.2", "0.5", "--xf", "0.5", "--phi", "0.05", "--n", "2", "--nsub", "1",
              "--seed", "3", "--strain", "1.5", "--record", "0.1", "--checkpoint-every", "0.3",
              "--snapshots", "0.5", "--quiet"]
COLLIDE = ["collide", "--ca", "0.2", "0.2", "--offset", "1.0", "--nsub", "2", "--x0", "2.5", "--x-end", "2.5",
           "--full", "--checkpoint-every", "0.5", "--quiet"]


class Scene:
    """How to start, resume and read one scene's run in a folder."""

    def __init__(self, name: str, folder: Path):
        self.name, self.folder = name, folder
        if name == "suspension":
            self.checkpoint = folder / "run" / "checkpoint.npz"
            self.fresh = [*SUSPENSION, "--out", str(folder / "run")]
        else:
            self.checkpoint = folder / "pair.npz"
            self.fresh = [*COLLIDE, "--checkpoint", str(self.checkpoint), "--out", str(folder / "pair.json")]

    def args(self) -> list[str]:
        """The workflow's rule: resume where a checkpoint exists, else start afresh."""
        if self.checkpoint.exists():
            return [*self.fresh, "--resume"]
        if self.name == "suspension":
            shutil.rmtree(self.folder / "run", ignore_errors=True)
        return self.fresh

    def result(self) -> dict:
        if self.name == "collide":
            return json.loads((self.folder / "pair.json").read_text())
        run = self.folder / "run"
        with open(run / "series.csv") as fh:
            rows = list(csv.reader(fh))
        return {"header": rows[0], "keys": [(r[0], r[1]) for r in rows[1:]],
                "values": np.array([[float(x) for x in r] for r in rows[1:]]),
                "state": read_checkpoint(run / "checkpoint.npz", ["state"])["state"],
                "summary": json.loads((run / "summary.json").read_text()),
                "frames": sorted(p.name for p in run.glob("snapshots*") if p.is_file())}


def start(args, wrapper=()) -> subprocess.Popen:
    cmd = [sys.executable, "-m", *(wrapper or ["bie"]), *args]
    return subprocess.Popen(cmd, cwd=ROOT, env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def finish(p: subprocess.Popen, timeout: float = 300) -> str:
    err = p.communicate(timeout=timeout)[1]
    assert p.returncode == 0, err
    return err


def reference(scene: Scene) -> float:
    """Run uninterrupted; return its wall time (the window the kills are drawn from)."""
    t = time.perf_counter()
    finish(start(scene.fresh))
    return time.perf_counter() - t


def assert_same_run(ref: dict, got: dict, scene: str) -> None:
    if scene == "collide":
        assert got["steps"] == ref["steps"]
        assert got["trajectory"] == ref["trajectory"] and got["Delta"] == ref["Delta"]
        return
    assert got["header"] == ref["header"]
    assert got["keys"] == ref["keys"], "series rows missing, repeated or out of order"
    assert len(set(got["keys"])) == len(got["keys"])
    diff = max(np.abs(got["values"] - ref["values"]).max(), np.abs(got["state"] - ref["state"]).max())
    print(f"suspension: largest difference from the uninterrupted run {diff:.3g}")
    assert diff <= 1e-10
    assert got["summary"]["steps"] == ref["summary"]["steps"]
    assert got["summary"]["status"] == "finished"
    assert got["frames"] == ref["frames"]


def killed_at_random(scene: Scene, window: float, rng, sessions: int = 200) -> dict:
    """Run, kill with SIGKILL at a moment drawn uniformly over ``window`` s of the session, and
    continue, until a session ends before its kill; return the counts."""
    n = {"kills": 0, "resumes": 0, "fresh_starts": 0, "kills_inside_a_write": 0}
    last_t = -1.0
    for _ in range(sessions):
        args = scene.args()
        n["resumes" if "--resume" in args else "fresh_starts"] += 1
        p = start(args)
        try:
            p.wait(timeout=rng.uniform(0.05, window))
            finish(p)                          # ended before its kill: the run is done
            return n
        except subprocess.TimeoutExpired:
            p.send_signal(signal.SIGKILL)
            p.communicate()
            n["kills"] += 1
        n["kills_inside_a_write"] += bool(temporaries(scene.checkpoint))
        if scene.checkpoint.exists():
            meta = json.loads(str(read_checkpoint(scene.checkpoint, ["meta"])["meta"]))
            assert meta["t"] >= last_t - 1e-12, "a kill put an older checkpoint in place"
            last_t = meta["t"]
    raise AssertionError(f"the run did not finish in {sessions} sessions: {n}")


@pytest.fixture(scope="module")
def references(tmp_path_factory):
    out = {}
    for name in ("suspension", "collide"):
        scene = Scene(name, tmp_path_factory.mktemp(f"ref_{name}"))
        wall = reference(scene)
        out[name] = (scene.result(), wall)
    return out


def _random_kills(references, tmp_path, name, kills, seed):
    """Chains of killed and continued sessions, each from a fresh start to its end and each
    ending as the uninterrupted run, until ``kills`` kills are made; returns the counts."""
    ref, wall = references[name]
    rng = np.random.default_rng(seed)
    total = {"chains": 0}
    while total.get("kills", 0) < kills:
        scene = Scene(name, tmp_path / f"chain{total['chains']}")
        n = killed_at_random(scene, wall, rng)
        assert_same_run(ref, scene.result(), name)
        assert temporaries(scene.checkpoint) == []
        total["chains"] += 1
        for k, v in n.items():
            total[k] = total.get(k, 0) + v
    print(f"{name}: {total}")
    return total


@pytest.mark.parametrize("name", ["suspension", "collide"])
def test_killed_runs_resume_to_the_uninterrupted_result(references, tmp_path, name):
    _random_kills(references, tmp_path, name, kills=2, seed=11)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["suspension", "collide"])
def test_many_kills_resume_to_the_uninterrupted_result(references, tmp_path, name):
    _random_kills(references, tmp_path, name, kills=25, seed=2024)


@pytest.mark.parametrize("name", ["suspension", "collide"])
def test_a_kill_inside_a_checkpoint_write_keeps_the_previous_checkpoint(references, tmp_path, name):
    """Killed with half of its second checkpoint written: the first is intact and in place, the
    half-written temporary beside it is cleared by the resume, and the run ends as if never
    stopped."""
    scene = Scene(name, tmp_path)
    marker = tmp_path / "inside"
    p = start(["hang", "2", str(marker), *scene.fresh], wrapper=["tests.bie._faulty_save"])
    t0 = time.time()
    while not marker.exists() and p.poll() is None and time.time() - t0 < 300:
        time.sleep(0.02)
    assert marker.exists(), p.communicate()[1]
    p.send_signal(signal.SIGKILL)
    p.communicate()
    first = json.loads(str(read_checkpoint(scene.checkpoint, ["meta"])["meta"]))
    assert 0 < first["t"] < 0.75 and len(temporaries(scene.checkpoint)) == 1
    finish(start(scene.args()))
    assert temporaries(scene.checkpoint) == []
    assert_same_run(references[name][0], scene.result(), name)


@pytest.mark.parametrize("name", ["suspension", "collide"])
def test_a_disk_full_inside_a_checkpoint_write_keeps_the_previous_checkpoint(references, tmp_path, name):
    """ENOSPC half-way through the second checkpoint: one line naming the file, exit 1, the first
    checkpoint intact and no temporary left; once there is room a resume ends the run as if it
    had never failed."""
    scene = Scene(name, tmp_path)
    p = start(["full", "2", str(tmp_path / "unused"), *scene.fresh], wrapper=["tests.bie._faulty_save"])
    err = p.communicate(timeout=300)[1]
    assert p.returncode == 1, err
    last = err.strip().splitlines()[-1]
    assert f"no space left on device writing {scene.checkpoint}" in last and "internal error" not in err, err
    first = json.loads(str(read_checkpoint(scene.checkpoint, ["meta"])["meta"]))
    assert 0 < first["t"] < 0.75 and temporaries(scene.checkpoint) == []
    if name == "suspension":
        summary = json.loads((tmp_path / "run" / "summary.json").read_text())
        assert summary["status"] == "failed" and "no space left on device" in summary["failure"]
    finish(start(scene.args()))
    assert_same_run(references[name][0], scene.result(), name)
