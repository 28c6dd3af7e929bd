"""The trial campaign (``python -m cassie_control trials``): runs end to end, and a trial is
reproducible from its seed."""

import json
import subprocess
import sys

import pytest

from cassie_control import trials


def test_sign_test_exact():
    assert trials.sign_test(0, 0) == 1.0
    assert trials.sign_test(10, 0) == pytest.approx(2 / 2 ** 10)
    assert trials.sign_test(3, 3) == 1.0
    assert trials.sign_test(1, 6) == pytest.approx(2 * (1 + 7) / 2 ** 7)


def test_settings_of_conditions():
    off = trials.settings_for("off")
    assert "enabled = false" in off
    det = trials.settings_for("detected_feet")
    assert 'projection_window = "detected"' in det and "[objectives.left_toe]\nprojected = false" in det
    from cassie_control import Controller
    for c in trials.CONDITIONS:
        Controller(settings=trials.settings_for(c))  # every condition is valid settings


@pytest.mark.parametrize("source,magnitude", [("terrain", 0.03), ("timing", 0.03), ("push", 60.0), ("model", 0.2)])
def test_trial_reproduces_from_its_seed(source, magnitude):
    spec = {"speed": 1.0, "condition": "nominal", "source": source, "magnitude": magnitude, "seed": 3, "duration": 2.5}
    a, b = trials.run_trial(spec), trials.run_trial(spec)
    assert json.dumps(a) == json.dumps(b)
    assert a["duration"] > 0 and "peak_foot_pred" in a


def test_campaign_end_to_end(tmp_path):
    out = tmp_path / "t.jsonl"
    doc = tmp_path / "experiments.md"
    doc.write_text("# Experiments\n\n<!-- other:start -->\nkeep\n<!-- other:end -->\n")
    cmd = [sys.executable, "-m", "cassie_control", "trials", "--n", "2", "--duration", "2.5", "--speeds", "1.0",
           "--conditions", "off,detected", "--terrain", "0.02", "--timing", "0", "--terrain-sweep", "0.01",
           "--sweep-conditions", "off,detected", "--push", "0", "--model-error", "0", "--workers", "2",
           "--out", str(out), "--plots", str(tmp_path), "--doc", str(doc), "--no-progress"]
    subprocess.run(cmd, check=True, capture_output=True, timeout=300)
    rows = [json.loads(l) for l in out.read_text().splitlines()]
    assert len(rows) == 8  # 2 magnitudes x 2 conditions x 2 seeds
    text = doc.read_text()
    assert "<!-- trials:start -->" in text and "keep" in text and "| 1.0 | terrain ±2 cm | detected |" in text
    assert (tmp_path / "trials_falls.png").exists() and (tmp_path / "trials_fig4.png").exists()


def test_settings_option_is_the_base_of_every_condition(tmp_path):
    """``--settings``: each condition is applied on top of the given file, in every worker."""
    from cassie_control import Controller
    text = Controller.default_settings().replace("stance_duration = ", "stance_duration = 0.27 #", 1)
    assert text != Controller.default_settings()
    try:
        trials._set_base_settings(text)
        for condition in ("off", "nominal"):
            s = trials.settings_for(condition)
            assert "stance_duration = 0.27" in s
            Controller(settings=s)  # valid settings
    finally:
        trials._set_base_settings(None)
    assert "stance_duration = 0.27" not in trials.settings_for("off")
    # A settings file the controller refuses is an error before any trial runs.
    bad = tmp_path / "bad.toml"
    bad.write_text("[gait]\nstance_duration = -1.0\n")
    proc = subprocess.run([sys.executable, "-m", "cassie_control", "trials", "--n", "1", "--speeds", "1",
                           "--conditions", "off", "--settings", str(bad), "--no-doc", "--no-progress",
                           "--out", str(tmp_path / "t.jsonl"), "--plots", str(tmp_path)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode != 0
    assert "stance_duration" in (proc.stderr + proc.stdout)
