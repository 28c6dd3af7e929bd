"""Trial backends (cassie_control.backends): streaming to JSONL, resuming an interrupted campaign,
and Ray giving the process pool's results bit for bit."""

import json

import pytest

from cassie_control import backends as B
from cassie_control import trials


def _square(spec):
    return {"x": spec["x"], "sq": spec["x"] ** 2, "tag": spec["tag"]}


def _key(r):
    return str(r["x"])


def test_stream_writes_every_result_and_resume_skips_recorded_ones(tmp_path):
    out = tmp_path / "t.jsonl"
    with B.Backend("process", 2) as be:
        rows = B.stream(be, _square, [{"x": x, "tag": "first"} for x in range(3)], out, _key, progress=False)
        assert [r["sq"] for r in rows] == [0, 1, 4]
        assert sorted(json.loads(l)["x"] for l in out.read_text().splitlines()) == [0, 1, 2]
        # Interrupted: one trial lost, and a torn last line.
        lines = out.read_text().splitlines()
        kept = [l for l in lines if json.loads(l)["x"] != 1]
        out.write_text("\n".join(kept) + '\n{"x": 1, "sq"')
        specs = [{"x": x, "tag": "second"} for x in range(5)]
        rows = B.stream(be, _square, specs, out, _key, resume=True, progress=False)
    assert [r["x"] for r in rows] == [0, 1, 2, 3, 4]  # spec order
    tags = {r["x"]: r["tag"] for r in rows}
    assert tags == {0: "first", 1: "second", 2: "first", 3: "second", 4: "second"}  # only the missing ones ran
    parsed = [json.loads(l) for l in out.read_text().splitlines()]  # every line parses (torn one dropped)
    assert sorted(r["x"] for r in parsed) == [0, 1, 2, 3, 4]
    # Without --resume the file is rewritten.
    with B.Backend("process", 1) as be:
        B.stream(be, _square, [{"x": 7, "tag": "new"}], out, _key, progress=False)
    assert [json.loads(l)["x"] for l in out.read_text().splitlines()] == [7]


def test_bad_backend_arguments_are_clear_errors():
    with pytest.raises(ValueError, match="unknown backend"):
        B.Backend("dask")
    with pytest.raises(ValueError, match="--address needs --backend ray"):
        B.Backend("process", address="auto")


def test_ray_missing_gives_the_install_hint(monkeypatch):
    import builtins
    real = builtins.__import__

    def no_ray(name, *a, **k):
        if name == "ray" or name.startswith("ray."):
            raise ImportError("no ray")
        return real(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", no_ray)
    assert not B.ray_available()
    with pytest.raises(RuntimeError, match="pip install 'ray==2.60.0'"):
        with B.Backend("ray", 1):
            pass


def test_ray_results_equal_the_process_pool_bit_for_bit(tmp_path):
    pytest.importorskip("ray", reason="Ray is an optional dependency (pip install ray==2.60.0)")
    specs = [trials.make_spec(1.0, "nominal", "terrain=0.02+timing=0.03", 1, 1.5, "est", realism="ideal"),
             trials.make_spec(1.0, "off", "push=60+mass=0.2", 2, 1.5, "true", realism="ideal")]
    got = {}
    for kind in ("process", "ray"):
        with B.Backend(kind, 2, init=trials._init_worker, init_args=(None,)) as be:
            got[kind] = B.stream(be, trials.run_trial, specs, tmp_path / f"{kind}.jsonl", trials.trial_key, progress=False)
    assert [json.dumps(r) for r in got["ray"]] == [json.dumps(r) for r in got["process"]]
    assert got["ray"][0]["duration"] > 0 and got["ray"][0]["state"] == "est"
