"""Where the trials run: a local process pool (default) or Ray, streaming results to a JSONL file.

``Backend`` is a context manager with ``map_unordered(fn, specs)`` yielding ``(spec, result)`` as
trials finish. Both backends call the same picklable ``fn(spec)`` in a fresh worker whose module
state was set by ``init(*init_args)``, so a trial gives the same numbers, bit for bit, on either
(tests/python/test_backends.py).

- ``process``: ``concurrent.futures.ProcessPoolExecutor`` with ``workers`` processes.
- ``ray``: ``ray.init()`` of a local instance with ``num_cpus = workers`` (bound to 127.0.0.1, no
  dashboard), or, with ``address`` (e.g. ``ray://head:10001`` or ``auto``), the existing cluster
  there; one task per trial with ``num_cpus = 1``. Every node must have this project set up
  (``scripts/setup``: the same ``cassie_control`` build and models). Ray is an optional
  dependency: without it, ``--backend ray`` fails with an error saying how to install it.

``stream(...)`` adds the JSONL file: one line per finished trial, flushed as it lands, and
``resume``: trials whose key (``trial_key``) is already in the file are not run again (a partly
written last line from an interrupted run is dropped).
"""

from __future__ import annotations

import json
import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Callable, Iterable, Iterator, Sequence

BACKENDS = ("process", "ray")
RAY_HINT = ("Ray is not installed in this environment: `.venv/bin/pip install 'ray==2.60.0'` "
            "(or re-run scripts/setup), or use the default --backend process")


def ray_available() -> bool:
    try:
        import ray  # noqa: F401
    except ImportError:
        return False
    return True


class Backend:
    """A pool of workers (``process`` or ``ray``); use as a context manager."""

    def __init__(self, kind: str = "process", workers: int | None = None, address: str | None = None,
                 init: Callable | None = None, init_args: tuple = ()):
        if kind not in BACKENDS:
            raise ValueError(f"unknown backend {kind!r} (one of {', '.join(BACKENDS)})")
        if address is not None and kind != "ray":
            raise ValueError("--address needs --backend ray")
        self.kind, self.workers, self.address = kind, max(1, int(workers or os.cpu_count() or 1)), address
        self.init, self.init_args = init, init_args
        self._pool = None
        self._ray = None
        self._started_ray = False

    def __enter__(self) -> "Backend":
        if self.kind == "process":
            self._pool = ProcessPoolExecutor(max_workers=self.workers, initializer=self.init, initargs=self.init_args)
        else:
            try:
                import ray
            except ImportError:
                raise RuntimeError(RAY_HINT) from None
            self._ray = ray
            if not ray.is_initialized():
                if self.address is None:
                    ray.init(num_cpus=self.workers, include_dashboard=False, _node_ip_address="127.0.0.1",
                             log_to_driver=False, configure_logging=False)
                else:
                    ray.init(address=self.address, log_to_driver=False, configure_logging=False)
                self._started_ray = True
        return self

    def __exit__(self, *exc) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
        if self._started_ray:
            self._ray.shutdown()
            self._started_ray = False

    def map_unordered(self, fn: Callable, specs: Sequence) -> Iterator[tuple[object, object]]:
        """(spec, fn(spec)) as each finishes."""
        if self.kind == "process":
            futs = {self._pool.submit(fn, s): s for s in specs}
            for f in as_completed(futs):
                yield futs[f], f.result()
            return
        ray = self._ray
        task = ray.remote(num_cpus=1)(_ray_call)
        init_ref = ray.put((self.init, self.init_args))
        refs = {task.remote(init_ref, fn, s): s for s in specs}
        pending = list(refs)
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for r in done:
                yield refs[r], ray.get(r)


def _ray_call(init_and_args, fn, spec):
    init, args = init_and_args
    if init is not None:
        init(*args)
    return fn(spec)


def read_jsonl(path: Path) -> list[dict]:
    """Rows of a JSONL file; lines that do not parse (an interrupted write) are dropped."""
    rows = []
    if not path.exists():
        return rows
    for line in path.read_text().splitlines():
        if not line.strip():
            continue
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return rows


def stream(backend: Backend, fn: Callable, specs: Sequence[dict], out: Path, key: Callable[[dict], str],
           resume: bool = False, progress: bool = True, desc: str = "trials") -> list[dict]:
    """Runs ``specs`` on ``backend``, appending one JSON line per result to ``out`` as it
    finishes (flushed). With ``resume``, rows already in ``out`` whose ``key`` matches a spec's are
    kept and those specs skipped; without, ``out`` is rewritten. Returns every row of this
    campaign (kept + new), in the order of ``specs``."""
    out.parent.mkdir(parents=True, exist_ok=True)
    wanted = {key(s): s for s in specs}
    kept: dict[str, dict] = {}
    if resume:
        previous = read_jsonl(out)
        for r in previous:
            k = key(r)
            if k in wanted:
                kept[k] = r
        # Rewrite with the parsed rows only (a torn last line would glue onto the next append);
        # rows of other campaigns in the file are kept too.
        out.write_text("".join(json.dumps(r) + "\n" for r in previous))
    todo = [s for k, s in wanted.items() if k not in kept]
    got: dict[str, dict] = dict(kept)
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=len(wanted), initial=len(kept), unit="trial", desc=desc, mininterval=1.0)
    with out.open("a" if resume else "w") as f:
        for spec, row in backend.map_unordered(fn, todo):
            f.write(json.dumps(row) + "\n")
            f.flush()
            got[key(spec)] = row
            if bar is not None:
                bar.update(1)
    if bar is not None:
        bar.close()
    return [got[k] for k in wanted]


def run_all(backend: Backend, fn: Callable, specs: Iterable) -> list:
    """Results of ``fn`` on ``specs`` in spec order (no file)."""
    specs = list(specs)
    res = {}
    for i, (s, r) in enumerate(backend.map_unordered(_Indexed(fn), list(enumerate(specs)))):
        res[s[0]] = r
    return [res[i] for i in range(len(specs))]


class _Indexed:
    """``fn`` applied to the second item of (index, spec) (picklable)."""

    def __init__(self, fn):
        self.fn = fn

    def __call__(self, item):
        return self.fn(item[1])
