"""margio.runfolder.run_status: how a suspension run ended, from its summary.json."""
import json

from margio.runfolder import FOLD_FAILURE, fold_event, run_status


def test_run_status_tells_a_fold_from_other_endings(tmp_path):
    assert run_status(tmp_path) is None                     # still running: no summary
    for summary, want in (({"status": "finished"}, "finished"), ({"status": "stopped"}, "stopped"),
                          ({"status": "failed", "failure": f"step 9: capsule 3 has {FOLD_FAILURE} (…)"},
                           "failed: fold"),
                          ({"status": "failed", "failure": "capsule 1 volume error 2e-2 exceeds 0.01"},
                           "failed")):
        (tmp_path / "summary.json").write_text(json.dumps(summary))
        assert run_status(tmp_path) == want



def test_fold_event_reads_a_fold_and_only_a_fold():
    """A fold without contact has no neighbour; another failure, a run that did not fail, and a
    contact line naming another capsule than the one that folded give no neighbour or no event."""
    line = f"step 9 (t = 12.5, dt = 0.1): capsule 3 has {FOLD_FAILURE} (…); reduce the time step"
    assert fold_event({"status": "failed", "failure": line}) == {
        "strain": 12.5, "capsule": 3, "neighbour": None, "gap": None}
    contact = line + "; capsule 3 was 0.12 from capsule 7: a fold in contact, …"
    assert fold_event({"status": "failed", "failure": contact})["neighbour"] == 7
    other = line + "; capsule 4 was 0.12 from capsule 7: a fold in contact, …"
    assert fold_event({"status": "failed", "failure": other})["neighbour"] is None
    assert fold_event({"status": "stopped", "failure": line}) is None
    assert fold_event({"status": "failed", "failure": "step 9 (t = 1, dt = 0.1): capsule 1 area jumped"}) is None
    assert fold_event(None) is None
