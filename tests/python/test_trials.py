"""The trial campaign (``python -m cassie_control trials``): runs end to end, resumes, runs the gain
margin, and a trial is reproducible from its seed."""

import argparse
import json
import subprocess
import sys

import numpy as np
import pytest

from cassie_control import trials
from cassie_control import trials_report as TR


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


def test_gain_factor_scales_the_feet_and_pelvis_kd():
    import tomllib
    s = tomllib.loads(trials.settings_for("nominal", kd_scale=2.0))["objectives"]
    assert s["left_foot"]["kd"] == [10.0, 10.0, 10.0] and s["right_foot"]["kd"] == [10.0, 10.0, 10.0]
    assert s["pelvis_rot"]["kd"] == [20.0, 20.0, 10.0]
    assert s["pelvis_trans_left_stance"]["kd"] == [0.0, 20.0, 10.0]  # the shipped override, × 2
    assert s["pelvis_trans_left_stance"]["kp"] == [0.0, 40.0, 115.0]  # Kp untouched
    assert "kd" not in s.get("left_toe", {})
    assert trials.settings_sha(trials.settings_for("nominal", kd_scale=2.0)) != trials.settings_sha(trials.settings_for("nominal"))


def test_gain_defaults_are_the_controllers_own():
    """Writing GAIN_OBJECTIVES' Kd explicitly changes nothing: they are the Rust defaults."""
    from cassie_control import realism
    from cassie_control.sim import simulate
    base = trials.settings_for("nominal")
    explicit = base
    for name, kd in trials.GAIN_OBJECTIVES.items():
        explicit = trials.set_toml(explicit, f"objectives.{name}", "kd", str(kd))
    assert explicit != base
    us = []
    for text in (base, explicit):
        u = []
        simulate(duration=0.6, speed=1.0, settings=text, realism=realism.Realism.ideal(),
                 on_tick=lambda t, c, d: u.append(np.array(c.record()["u"])))
        us.append(np.array(u))
    assert us[0].shape == us[1].shape and np.array_equal(us[0], us[1])
    # ... and a different Kd would have changed the torques.
    u2 = []
    simulate(duration=0.6, speed=1.0, settings=trials.settings_for("nominal", kd_scale=1.5), realism=realism.Realism.ideal(),
             on_tick=lambda t, c, d: u2.append(np.array(c.record()["u"])))
    assert not np.array_equal(us[0][:len(u2)], np.array(u2)[:len(us[0])])


@pytest.mark.parametrize("sources,state", [("terrain=0.03+timing=0.03", "true"), ("push=60+payload=5", "true"),
                                           ("mass=0.2+stiffness=0.2+height=0.03", "true"), ("contact=0.005", "est"),
                                           ("none", "robot")])
def test_trial_reproduces_from_its_seed(sources, state):
    spec = trials.make_spec(1.0, "nominal", sources, 3, 2.2, state, realism="ideal")
    a, b = trials.run_trial(spec), trials.run_trial(spec)
    assert json.dumps(a) == json.dumps(b)
    assert a["duration"] > 0 and "du_impact_p99" in a and "limit_run_max" in a
    assert ("vel_err_rms" in a) == (state in ("est", "robot"))
    # Running moves the joints, well below any motor's no-load speed in 2 s at 1 m/s.
    assert 0.5 < a["peak_joint_rate"] < 16.0 and a["peak_joint_rate_name"].endswith("_motor")


def _campaign(tmp_path, *extra):
    out = tmp_path / "t.jsonl"
    doc = tmp_path / "experiments.md"
    if not doc.exists():
        doc.write_text("# Experiments\n\n<!-- other:start -->\nkeep\n<!-- other:end -->\n")
    cmd = [sys.executable, "-m", "cassie_control", "trials", "--n", "2", "--duration", "2.5", "--speeds", "1.0",
           "--conditions", "off,detected", "--terrain", "0.02", "--timing", "0", "--terrain-sweep", "",
           "--push", "0", "--model-error", "0", "--workers", "2", "--realism", "ideal", "--no-estimator",
           "--out", str(out), "--plots", str(tmp_path), "--doc", str(doc), "--no-progress", *extra]
    subprocess.run(cmd, check=True, capture_output=True, timeout=400)
    return out, doc


def test_campaign_end_to_end_and_resume(tmp_path):
    out, doc = _campaign(tmp_path, "--sources", "payload=5")
    rows = [json.loads(l) for l in out.read_text().splitlines()]
    assert len(rows) == 8  # 2 source cells x 2 conditions x 2 seeds
    text = doc.read_text()
    assert "<!-- trials:start -->" in text and "keep" in text
    assert "| 1.0 | terrain ±2 cm (ideal, true state) | detected |" in text and "payload +5 kg" in text
    assert "max Δu p99 near TD" in text
    # Every markdown table row has as many cells as its header (no stray "|" in a cell).
    section = text.split("<!-- trials:start -->")[1].split("<!-- trials:end -->")[0]
    for block in section.split("\n\n"):
        rows = [l for l in block.splitlines() if l.startswith("|")]
        if rows:
            assert len({l.count("|") for l in rows}) == 1, block
    assert (tmp_path / "trials_fig4.png").exists()
    # Interrupted: two trials lost. --resume runs only those, and gives them back identically.
    lines = out.read_text().splitlines()
    out.write_text("\n".join(lines[:6]) + "\n")
    before = out.stat().st_mtime_ns
    _campaign(tmp_path, "--sources", "payload=5", "--resume", "--no-fig4")
    again = out.read_text().splitlines()
    assert again[:6] == lines[:6] and out.stat().st_mtime_ns > before
    key = lambda l: trials.trial_key(json.loads(l))  # noqa: E731
    assert {key(l): l for l in again} == {key(l): l for l in lines}


def test_gain_margin_mode(tmp_path):
    out, doc = _campaign(tmp_path, "--gain-margin", "--gain-factors", "1,4", "--n", "1", "--duration", "1.5",
                         "--conditions", "off,nominal")
    rows = [json.loads(l) for l in out.read_text().splitlines()]
    assert sorted((r["condition"], r["kd_scale"]) for r in rows) == [("nominal", 1.0), ("nominal", 4.0), ("off", 1.0), ("off", 4.0)]
    assert all(r["sources"] == "none" for r in rows)
    text = doc.read_text()
    assert "<!-- gain-margin:start -->" in text and "falls / N at Kd ×1 | ×4" in text


def test_gain_margin_is_the_highest_factor_with_no_fall_at_or_below():
    def cell(k, falls):
        return {"speed": 1.0, "sources": "none", "realism": "", "state": "true", "condition": "off", "kd_scale": k,
                "falls": falls, "n": 4, "du_impact_p99": None}
    gm = TR.gain_margin([cell(1.0, 0), cell(1.5, 0), cell(2.0, 1), cell(3.0, 0)])
    assert gm[0]["margin"] == 1.5  # 3.0 had no fall, but 2.0 did
    assert TR.gain_margin([cell(1.0, 2)])[0]["margin"] is None


def test_cells_compose_states_realism_and_mismatch():
    p = argparse.ArgumentParser()
    trials.add_arguments(p)
    args = p.parse_args(["--n", "2", "--speeds", "0,1", "--conditions", "off,nominal", "--terrain", "0", "--timing", "0",
                         "--terrain-sweep", "", "--push", "0", "--model-error", "0", "--sources", "mismatch",
                         "--state", "est,true", "--realism", "hardware,ideal"])
    specs = trials.cells(args)
    assert len(specs) == 2 * 2 * 2 * 2 * 2 * len(trials.MISMATCH)  # seeds x conditions x speeds x states x realism x sources
    assert {s["sources"] for s in specs} == set(trials.MISMATCH)
    assert len({trials.trial_key(s) for s in specs}) == len(specs)
    with pytest.raises(SystemExit):
        p.parse_args(["--sources", "wind=3"])


def test_bad_settings_and_missing_ray_are_clear_errors(tmp_path):
    from cassie_control import backends
    bad = tmp_path / "bad.toml"
    bad.write_text("[gait]\nstance_duration = -1.0\n")
    proc = subprocess.run([sys.executable, "-m", "cassie_control", "trials", "--n", "1", "--speeds", "1",
                           "--conditions", "off", "--settings", str(bad), "--no-doc", "--no-progress",
                           "--out", str(tmp_path / "t.jsonl"), "--plots", str(tmp_path)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode != 0
    assert "stance_duration" in (proc.stderr + proc.stdout)
    if not backends.ray_available():
        proc = subprocess.run([sys.executable, "-m", "cassie_control", "trials", "--backend", "ray", "--no-doc"],
                              capture_output=True, text=True, timeout=120)
        assert proc.returncode == 2 and "pip install" in proc.stderr


def test_settings_option_is_the_base_of_every_condition():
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


def test_contact_source_overrides_the_realism_contact():
    """simulate writes Realism.contact_timeconst into every contact geom: the contact source must
    reach the simulation through it (else both trials would run the realism's 5 ms contact)."""
    runs = {}
    for tau in (0.002, 0.02):
        # 2 s: the controller stands 1 s first, then runs (the contact must change the run).
        runs[tau] = trials.run_trial(trials.make_spec(0.0, "off", f"contact={tau:g}", 0, 2.0, "true", realism="hardware"))
    assert runs[0.002]["contact_tau"] == 0.002
    strip = lambda r: {k: v for k, v in r.items() if k not in ("sources", "contact_tau", "settings_sha")}  # noqa: E731
    assert strip(runs[0.002]) != strip(runs[0.02])
    from cassie_control import realism
    assert realism.Realism.hardware().contact_timeconst not in (0.002, 0.02)


def test_delay_source_reaches_the_simulation():
    """The delay source lengthens the run's actuation delay: the torques of the same trial change
    (a run with the realism's own delay and one with 2 ms more differ), and the draw is recorded."""
    spec = lambda src: trials.make_spec(0.0, "off", src, 0, 2.0, "true", realism="hardware")  # noqa: E731
    plain, delayed = trials.run_trial(spec("none")), trials.run_trial(spec("delay=0.002"))
    assert delayed["extra_delay_s"] == 0.002
    keys = ("du_all_p99", "du_all_max", "mean_speed", "limit_fraction")
    assert any(plain[k] != delayed[k] for k in keys), {k: (plain[k], delayed[k]) for k in keys}


def test_define_a_condition_of_its_own():
    name, items = trials.define_condition("slow:off;gait.stance_duration=0.3;objectives.left_toe.projected=false")
    assert name == "slow" and items[:len(trials.CONDITIONS["off"])] == trials.CONDITIONS["off"]
    assert items[-1] == ("objectives.left_toe", "projected", "false")
    trials._register([(name, items)])
    try:
        text = trials.settings_for("slow")
        assert "stance_duration = 0.3" in text and "enabled = false" in text
        from cassie_control import Controller
        Controller(settings=text)
    finally:
        trials.CONDITIONS.pop("slow", None)
    for bad, msg in (("noname", "expected NAME"), ("x:nosuch;gait.a=1", "unknown base condition"), ("x:gait=1", "not table.key=value")):
        with pytest.raises(ValueError, match=msg):
            trials.define_condition(bad)
    proc = subprocess.run([sys.executable, "-m", "cassie_control", "trials", "--conditions", "off,legacy", "--no-doc",
                           "--n", "1", "--speeds", "1"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "unknown condition 'legacy'" in proc.stderr
    proc = subprocess.run([sys.executable, "-m", "cassie_control", "trials", "--conditions", "off,bad", "--no-doc",
                           "--define", "bad:off;gait.stance_duration=-1", "--n", "1", "--speeds", "1"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "condition 'bad'" in proc.stderr and "stance_duration" in proc.stderr


def test_a_condition_can_set_the_estimators_settings():
    """``estimator.TABLE.key`` overrides go to the observer's estimator settings, not the
    controller's; they change the trial's key; the loss source refuses the true state."""
    name, items = trials.define_condition("nogap:off;estimator.ekf.max_gap=0.005;estimator.main.encoder_noise_std=0.02")
    trials._register([(name, items)])
    try:
        text = trials.estimator_settings_for("nogap")
        import tomllib
        est = tomllib.loads(text)
        assert est["ekf"]["max_gap"] == 0.005 and est["encoder_noise_std"] == 0.02
        assert est["ekf"]["ground_height_std"] == 0.006  # the harness's settings underneath
        from cassie_control import Estimator
        Estimator(text)
        assert "max_gap" not in trials.settings_for("nogap")
        assert trials.estimator_settings_for("off") is None
        a = trials.make_spec(2.5, "off", "loss=0.009", 0, 5.0, state="robot")
        b = trials.make_spec(2.5, "nogap", "loss=0.009", 0, 5.0, state="robot")
        assert a["settings_sha"] != b["settings_sha"]
        with pytest.raises(ValueError, match="needs --state est or robot"):
            trials.run_trial(trials.make_spec(1.0, "off", "loss=0.009", 0, 2.0, state="true"))
    finally:
        trials.CONDITIONS.pop("nogap", None)


def test_the_imu_bias_sources_reach_the_estimators_imu(monkeypatch):
    """``accel_bias`` and ``gyro_bias``: the trial's simulated IMU gets the seed's drawn bias in
    place of the default one; without the estimator the sources are refused."""
    from cassie_control import estimation
    from cassie_control import sources as S

    seen = {}

    class Stop(Exception):
        pass

    def fake(**kwargs):
        seen.update(kwargs)
        raise Stop

    monkeypatch.setattr(estimation, "EstimatorObserver", fake)
    with pytest.raises(Stop):
        trials.run_trial(trials.make_spec(1.0, "off", "accel_bias=0.08", 5, 2.0, state="robot"))
    assert seen["accel_bias"] == S.build(S.parse("accel_bias=0.08"), 5, 2.0).imu_biases().get("accel_bias")
    assert "gyro_bias" not in seen
    seen.clear()
    with pytest.raises(Stop):
        trials.run_trial(trials.make_spec(1.0, "off", "gyro_bias=0.005", 5, 2.0, state="est"))
    assert seen["gyro_bias"] == S.build(S.parse("gyro_bias=0.005"), 5, 2.0).imu_biases().get("gyro_bias")
    seen.clear()
    with pytest.raises(Stop):
        trials.run_trial(trials.make_spec(1.0, "off", "none", 5, 2.0, state="robot"))
    assert "accel_bias" not in seen  # the observer's default bias
    with pytest.raises(ValueError, match="needs --state est or robot"):
        trials.run_trial(trials.make_spec(1.0, "off", "accel_bias=0.08", 0, 2.0, state="true"))
    with pytest.raises(ValueError, match="'gyro_bias' biases the estimator's IMU"):
        trials.run_trial(trials.make_spec(1.0, "off", "gyro_bias=0.005", 0, 2.0, state="true"))


def test_a_cell_that_repeats_one_run_says_so():
    """A deterministic cell (the payload on the true state) gives every seed the same run: the
    table says "one distinct run" instead of implying 16 independent trials; a cell whose trials
    differ does not."""
    def row(seed, fell, ttf, speed, cond="off", src="payload=5"):
        return {"speed": 2.0, "sources": src, "realism": "hardware", "state": "true", "kd_scale": 1.0, "condition": cond,
                "seed": seed, "fell": fell, "time_to_fall": ttf, "mean_speed": speed, "limit_run_max": 150}
    same = [row(k, True, 7.055, 1.5986) for k in range(16)]
    varied = [row(k, k % 4 == 0, 7.0 + k if k % 4 == 0 else None, 1.6 + 0.01 * k, src="mass=0.2") for k in range(16)]
    summary = TR.summarise(same + varied, ["off"])
    by_src = {s["sources"]: s for s in summary}
    assert by_src["payload=5"]["distinct"] == 1 and by_src["mass=0.2"]["distinct"] == 16
    text = TR.table(summary)
    payload_line = next(line for line in text.splitlines() if "payload" in line)
    mass_line = next(line for line in text.splitlines() if "mass" in line)
    assert "16 / 16 (one distinct run)" in payload_line
    assert "4 / 16 |" in mass_line and "distinct" not in mass_line
