"""Faults of the file system named with the file: a damaged checkpoint, a full disk, no permission."""
import errno
import os

import numpy as np
import pytest

from margio import files


def _checkpoint(path):
    np.savez(path, state=np.arange(1000.0), meta=np.array('{"t": 1.0}'))
    return path


@pytest.mark.parametrize("damage", ["truncated", "not_zip", "no_meta", "empty"])
def test_damaged_checkpoint_is_named_with_what_to_do(tmp_path, damage):
    p = _checkpoint(tmp_path / "run.npz")
    if damage == "truncated":
        p.write_bytes(p.read_bytes()[: p.stat().st_size // 2])
    elif damage == "not_zip":
        p.write_text("hello")
    elif damage == "no_meta":
        np.savez(p, state=np.zeros(3))
    else:
        p.write_bytes(b"")
    for read in (files.read_checkpoint, files.checkpoint_meta):
        with pytest.raises(files.DamagedFile) as e:
            read(p)
        msg = str(e.value)
        assert msg.startswith(f"{p} is damaged (") and "--resume needs an intact checkpoint" in msg
        assert "\n" not in msg


def test_intact_checkpoint_and_a_missing_one(tmp_path):
    p = _checkpoint(tmp_path / "run.npz")
    assert files.checkpoint_meta(p) == {"t": 1.0}
    assert set(files.read_checkpoint(p)) == {"state", "meta"}
    assert set(files.read_checkpoint(p, ["meta", "absent"])) == {"meta"}
    with pytest.raises(FileNotFoundError):  # not damage: there is no file
        files.read_checkpoint(tmp_path / "none.npz")


@pytest.mark.parametrize("code, words", [(errno.ENOSPC, "no space left on device"),
                                         (errno.EACCES, "permission denied"),
                                         (errno.EROFS, "read-only file system")])
@pytest.mark.parametrize("where", ["write", "create"])
def test_write_fault_names_the_file_and_keeps_the_old_one(tmp_path, monkeypatch, code, words, where):
    target = tmp_path / "out.json"
    target.write_text("old")

    def fault(*a, **k):
        raise OSError(code, os.strerror(code))

    if where == "create":  # the temporary file cannot be made
        monkeypatch.setattr(files.tempfile, "mkstemp", fault)
        with pytest.raises(files.WriteFault) as e:
            files.write_text(target, "new")
    else:  # the write itself fails half way
        with pytest.raises(files.WriteFault) as e:
            with files.atomic_path(target) as tmp:
                tmp.write_text("partial")
                fault()
    assert str(e.value) == f"{words} writing {target}" and e.value.errno == code
    assert target.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["out.json"]


def test_other_errors_pass_unchanged(tmp_path):
    with pytest.raises(OSError) as e:
        with files.atomic_path(tmp_path / "x.txt"):
            raise OSError(errno.EIO, "Input/output error")
    assert not isinstance(e.value, files.WriteFault) and e.value.errno == errno.EIO
    with pytest.raises(KeyError):
        with files.atomic_path(tmp_path / "y.txt"):
            raise KeyError("k")


def test_a_folder_removed_under_a_write_is_named(tmp_path, monkeypatch):
    target = tmp_path / "gone" / "out.json"
    target.parent.mkdir()
    real = files.tempfile.mkstemp

    def vanish(*a, **k):
        fd, tmp = real(*a, **k)
        os.close(fd)
        os.unlink(tmp)
        os.rmdir(target.parent)               # the folder goes while the run writes
        return os.open(os.devnull, os.O_RDONLY), tmp

    monkeypatch.setattr(files.tempfile, "mkstemp", vanish)
    with pytest.raises(files.WriteFault) as e:
        files.write_text(target, "new")
    assert str(e.value) == f"its folder vanished (removed during the run?) writing {target}"


@pytest.mark.parametrize("how", ["deleted", "replaced"])
def test_an_appended_file_that_vanishes_under_the_run_is_noticed(tmp_path, how):
    p = tmp_path / "series.csv"
    p.write_text("strain\n")
    f = files.AppendFile(p, "the rows so far are lost")
    f.write("0.5\n")
    assert p.read_text() == "strain\n0.5\n"
    if how == "deleted":
        p.unlink()
    else:
        p.rename(tmp_path / "old.csv")
        p.write_text("strain\n")
    with pytest.raises(files.VanishedFile) as e:
        f.write("1.0\n")
    f.close()
    assert str(e.value) == f"{p} was {'deleted' if how == 'deleted' else 'replaced by another file'} under the " \
                           f"run: the rows so far are lost"
    assert isinstance(e.value, files.WriteFault) and e.value.exit_code == 1


def test_a_killed_write_leaves_a_temporary_that_a_resume_clears(tmp_path):
    target = tmp_path / "checkpoint.npz"
    other = tmp_path / "checkpoint.npz.bak"
    other.write_text("kept")
    (tmp_path / "series.csv").write_text("kept")
    with pytest.raises(RuntimeError):
        with files.atomic_path(target) as tmp:
            tmp.write_bytes(b"half")
            left = tmp
            os.link(tmp, tmp_path / "copy")          # what a kill before the rename leaves
            raise RuntimeError
    os.rename(tmp_path / "copy", left)
    assert files.temporaries(target) == [left] and left.name.startswith(".checkpoint.")
    assert files.remove_stale_temporaries(target) == [left]
    assert files.temporaries(target) == [] and other.read_text() == "kept"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["checkpoint.npz.bak", "series.csv"]


def test_a_missing_input_inside_a_write_is_not_called_a_vanished_folder(tmp_path):
    """ENOENT names the folder only where the folder is gone; a writer's own missing file stays
    the FileNotFoundError it is."""
    target = tmp_path / "out.json"
    with pytest.raises(FileNotFoundError) as e:
        with files.atomic_path(target):
            open(tmp_path / "no_such_input.csv")
    assert not isinstance(e.value, files.WriteFault) and "no_such_input.csv" in str(e.value)
    assert list(tmp_path.iterdir()) == []
