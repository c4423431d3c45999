"""margio.runfolder.run_status: how a suspension run ended, from its summary.json."""
import json

from margio.runfolder import FOLD_FAILURE, run_status


def test_run_status_tells_a_fold_from_other_endings(tmp_path):
    assert run_status(tmp_path) is None                     # still running: no summary
    for summary, want in (({"status": "finished"}, "finished"), ({"status": "stopped"}, "stopped"),
                          ({"status": "failed", "failure": f"step 9: capsule 3 has {FOLD_FAILURE} (…)"},
                           "failed: fold"),
                          ({"status": "failed", "failure": "capsule 1 volume error 2e-2 exceeds 0.01"},
                           "failed")):
        (tmp_path / "summary.json").write_text(json.dumps(summary))
        assert run_status(tmp_path) == want

