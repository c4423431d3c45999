"""The scene driver: configurations refused with one clear line, outputs a scene does not write
refused, configurations read back from checkpoints, progress lines that leave the steps alone.

That a resumed run equals one never stopped is tested per scene (test_shear, test_collide,
test_suspension: test_restart_reproduces_the_uninterrupted_run)."""
import dataclasses
import json

import pytest

from bie.errors import GeometryError
from bie.repulsion import Repulsion
from bie.scenes.collide import CollideConfig
from bie.scenes.driver import Output, RunConfig, run
from bie.scenes.migrate import MigrateConfig
from bie.scenes.shear import ShearConfig
from bie.scenes.suspension import SuspensionConfig
from margio.files import checkpoint_meta

PAIR = dict(ca=(0.2, 0.2), offset=1.0, nsub=1, x0=2.0, x_end=2.0)
SUSPENSION = dict(ca=(0.2, 0.5), xf=0.5, phi=0.05, n=2, nsub=1, seed=3, record=0.1)


@pytest.mark.parametrize("make,match", [
    (lambda: ShearConfig(ca=0.0), "Ca must be > 0, got 0.0"),
    (lambda: ShearConfig(ca=0.2, strain=-1.0), "strain must be ≥ 0"),
    (lambda: ShearConfig(ca=0.2, every=0.0), "every must be > 0"),
    (lambda: ShearConfig(ca=0.2, nsub=9), r"nsub must be an integer in 1\.\.5, got 9"),
    (lambda: ShearConfig(ca=0.2, scheme="rk9"), "unknown scheme 'rk9'"),
    (lambda: ShearConfig(ca=0.2, dt=-0.1), "dt must be > 0"),
    (lambda: ShearConfig(ca=0.2, dt_factor=float("nan")), "dt_factor must be > 0"),
    (lambda: ShearConfig(ca=0.2, bending=-1e-3), "bending must be ≥ 0"),
    (lambda: MigrateConfig(ca=0.2, y0=1.05), "overlaps the wall"),
    (lambda: MigrateConfig(ca=0.2, y0=2.0, window=2.0, max_strain=5.0), "max_strain ≥ transient"),
    (lambda: MigrateConfig(ca=0.2, y0=2.0, geometry="slit", confinement=1.5), "confinement"),
    (lambda: CollideConfig(ca=(0.2, 0.5), offset=1.0, symmetric=True), "same Ca, radius and shape"),
    (lambda: CollideConfig(ca=(0.2, 0.2, 0.2), offset=1.0), "two capsules"),
    (lambda: CollideConfig(ca=(0.2, 0.2), offset=1.0, x0=1.0), r"must exceed 0.75 \(r1 \+ r2\) = 1.5"),
    (lambda: SuspensionConfig(**{**SUSPENSION, "xf": 0.25}, strain=1.0), "not a whole number"),
    (lambda: SuspensionConfig(**SUSPENSION, strain=1.0, start="sorted"), "start must be one of"),
    (lambda: SuspensionConfig(**SUSPENSION, strain=0.0), "strain must be > 0"),
])
def test_a_bad_configuration_is_refused_in_one_line_naming_the_setting(make, match):
    with pytest.raises(ValueError, match=match) as e:
        make()
    assert "\n" not in str(e.value)


def test_a_configuration_is_frozen_and_normalised():
    config = CollideConfig(ca=[0.2, 0.2], offset=1.0, shapes=["a.vtu", None])
    assert config.ca == (0.2, 0.2) and config.shapes[0].name == "a.vtu"
    assert config.solved_symmetric is False                 # another shape each
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.offset = 2.0
    assert ShearConfig(ca=0.2, quadrature=None).quadrature == RunConfig().quadrature


@pytest.mark.parametrize("config,out,match", [
    (MigrateConfig(ca=0.2, y0=2.0), Output(checkpoint="m.npz"), "migrate scene writes no checkpoint"),
    (ShearConfig(ca=0.2), Output(snapshots="s.pvd"), "shear scene writes no snapshots"),
    (CollideConfig(**PAIR), Output(folder="run"), "collide scene writes no folder"),
    (SuspensionConfig(**SUSPENSION, strain=0.1), Output(summary="s.json"), "writes no summary"),
    (SuspensionConfig(**SUSPENSION, strain=0.1), Output(), "writes a run folder"),
    (MigrateConfig(ca=0.2, y0=2.0), Output(resume=True), "resume needs a checkpoint"),
])
def test_an_output_the_scene_does_not_write_is_refused_before_the_run(config, out, match):
    with pytest.raises(ValueError, match=match):
        run(config, out)


def test_shear_and_collide_configurations_round_trip_through_their_checkpoints(tmp_path):
    """The configuration of a checkpoint's ``config`` record is the one that wrote it (with the
    settings the record does not keep given again), and resumes it."""
    shear = ShearConfig(ca=0.3, nsub=1, strain=0.2, bending=1e-3, dt_factor=0.4, every=0.05,
                        scheme="rk3")
    run(shear, Output(checkpoint=tmp_path / "s.npz"))
    record = checkpoint_meta(tmp_path / "s.npz")["config"]
    again = ShearConfig.from_checkpoint(record, strain=0.2)
    assert again == shear
    assert run(again, Output(checkpoint=tmp_path / "s.npz", resume=True))["strain"] == 0.2

    pair = CollideConfig(**PAIR, symmetric=False, far_gap=0.7, repulsion=Repulsion(0.2, 2.0))
    with pytest.raises(GeometryError, match="not separated"):     # its checkpoint is kept
        run(dataclasses.replace(pair, max_strain=0.3), Output(checkpoint=tmp_path / "c.npz"))
    record = checkpoint_meta(tmp_path / "c.npz")["config"]
    assert CollideConfig.from_checkpoint(record) == pair
    assert json.loads(json.dumps(CollideConfig.from_checkpoint(record).checkpoint_config())) == record


def test_a_suspension_configuration_round_trips_through_its_checkpoint(tmp_path):
    """The suspension's record keeps the suspension and its start, not the time step or the
    cadences (a resumed run may change them); a record without ``start`` is a random start."""
    config = SuspensionConfig(**SUSPENSION, strain=0.1, start="stratified", repulsion=(0.2, 2.0),
                              slit_tol=1e-3)
    run(config, Output(folder=tmp_path / "r"))
    record = checkpoint_meta(tmp_path / "r" / "checkpoint.npz")["config"]
    assert SuspensionConfig.from_checkpoint(record, strain=0.1, record=0.1) == config
    del record["start"]
    assert SuspensionConfig.from_checkpoint(record, strain=0.1).start == "random"


def test_progress_lines_leave_the_steps_of_a_resumed_run_alone(tmp_path):
    """A suspension resumed from a checkpoint between two records (checkpoint every 0.25,
    record every 0.1) takes the same steps and writes the same series with progress lines as
    without them: the progress task keeps the record's times."""
    config = SuspensionConfig(**SUSPENSION, strain=0.25, checkpoint_every=0.25)
    longer = dataclasses.replace(config, strain=0.6)
    lines = []
    for name, progress in (("quiet", None), ("talking", lines.append)):
        run(config, Output(folder=tmp_path / name))
        run(longer, Output(folder=tmp_path / name, resume=True, progress=progress))
    assert lines and lines[-1].startswith("suspension N=2 phi=0.05 xf=0.5: strain 0.60/0.6")
    quiet, talking = ((tmp_path / n / "series.csv").read_text() for n in ("quiet", "talking"))
    assert quiet == talking
    steps = [checkpoint_meta(tmp_path / n / "checkpoint.npz")["steps"] for n in ("quiet", "talking")]
    assert steps[0] == steps[1]


def test_a_summary_that_cannot_be_written_takes_the_shape_with_it(tmp_path, monkeypatch):
    """The shear scene's shape and summary are both written or neither."""
    from bie.scenes import driver

    def failing(path, summary):
        raise OSError("disk full")

    monkeypatch.setattr(driver, "_write_summary", failing)
    shape = tmp_path / "s.vtu"
    with pytest.raises(OSError, match="disk full"):
        run(ShearConfig(ca=0.2, nsub=1, strain=0.1), Output(summary=tmp_path / "s.json", shape=shape))
    assert not shape.exists()


def test_the_summary_records_the_code_and_the_starting_shapes(tmp_path):
    """Every summary names the commit the run started from; migrate's and collide's the shapes
    they started from and the Ca their shear summaries say."""
    path = tmp_path / "s.vtu"
    shear = run(ShearConfig(ca=0.2, nsub=1, strain=0.1), Output(summary=path.with_suffix(".json"),
                                                                 shape=path))
    assert "commit" in shear and "shape" not in shear
    s = run(MigrateConfig(ca=0.2, y0=2.0, nsub=1, shape=path, transient=0.1, window=0.1,
                          max_strain=0.4), Output(summary=tmp_path / "m.json"))
    assert s["shape"] == str(path) and s["shape_ca"] == 0.2 and "commit" in s
    assert (tmp_path / "m.json").exists()
    pair = run(CollideConfig(**{**PAIR, "shapes": (path, path)}))
    assert pair["shapes"] == [str(path)] * 2 and pair["shape_ca"] == [0.2, 0.2]
    assert run(CollideConfig(**PAIR))["shapes"] is None
