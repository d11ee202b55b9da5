"""Population studies: a scene checked against a sampled ANSUR II population over a design grid.

A study spec (the JSON of ``mannequin study``, see ``docs/study.md``) names a scene, a
population (``bodies``, ``seed``, ``sex``) and design variables that set the scene's numbers.
Each case is one body at one design point, solved by the engine's cold solve with its
ergonomics; the table has one row per case, in case order, whoever solved it.

>>> from mannequin.study import Study, run, accommodation, plot_accommodation
>>> study = Study.load("examples/workstation/study.json")
>>> table = run(study)                       # this machine's cores
>>> table = run(study, scheduler="tcp://head:8786")   # a Dask cluster
>>> summary = accommodation(table, study)
>>> plot_accommodation(summary, study, "accommodation.png")

Beyond one machine the cases go to a Dask cluster (``dask.distributed``) in chunks: the
scheduler retries a chunk whose worker is lost, and the rows are gathered in case order, so
the table equals the local one row for row.
"""

from __future__ import annotations

import os
import tempfile
from concurrent.futures import ThreadPoolExecutor, as_completed
from functools import lru_cache
from typing import TYPE_CHECKING, Any, Callable, Iterable, Optional, Union

from ._mannequin import MannequinError, Study

if TYPE_CHECKING:  # pragma: no cover
    import pandas

__all__ = [
    "Study",
    "run",
    "run_rows",
    "accommodation",
    "plot_accommodation",
    "write_table",
    "chunks",
]


def chunks(cases: int, size: int) -> list[tuple[int, int]]:
    """The ranges ``(start, end)`` that cover ``0..cases`` in pieces of at most ``size``."""
    if size < 1:
        raise ValueError(f"chunk size must be at least 1, not {size}")
    return [(s, min(s + size, cases)) for s in range(0, cases, size)]


@lru_cache(maxsize=8)
def _study_of(spec_json: str) -> Study:
    # One study per spec per worker process: building it reads the scene once.
    return Study(spec_json)


def _run_chunk(spec_json: str, start: int, end: int) -> list[dict[str, Any]]:
    """Solves cases ``start..end`` of the study of ``spec_json`` (runs on a Dask worker)."""
    return _study_of(spec_json).run_cases(start, end)


def _progress(total: int, enabled: bool):
    if not enabled:
        return None
    try:
        from tqdm.auto import tqdm
    except ImportError:  # the bar is optional
        return None
    return tqdm(total=total, unit="case", desc="study")


def run_rows(
    study: Study,
    *,
    scheduler: Union[None, str, Any] = None,
    chunk: Optional[int] = None,
    workers: Optional[int] = None,
    retries: int = 3,
    progress: bool = True,
    on_chunk: Optional[Callable[[int, int], None]] = None,
) -> list[dict[str, Any]]:
    """Every case of ``study``, as a list of row dicts in case order.

    ``scheduler`` is ``None`` or ``"local"`` (threads on this machine's cores: the engine
    releases the GIL while it solves), a Dask cluster's address (``"tcp://host:8786"``) or a
    ``dask.distributed.Client``. On Dask the cases go out in chunks of ``chunk`` cases (by
    default about four chunks per worker thread), each retried up to ``retries`` times when
    its worker is lost. ``on_chunk(done, total)`` is called after each chunk with the
    number of cases gathered so far.
    """
    n = study.cases
    if scheduler is None or scheduler == "local":
        threads = workers or os.cpu_count() or 1
        size = chunk or max(1, min(64, n // (4 * threads) or 1))
        parts = chunks(n, size)
        bar = _progress(n, progress)
        out: list[Optional[list[dict[str, Any]]]] = [None] * len(parts)
        with ThreadPoolExecutor(max_workers=threads) as pool:
            futures = {pool.submit(study.run_cases, s, e): k for k, (s, e) in enumerate(parts)}
            done = 0
            for f in as_completed(futures):
                k = futures[f]
                out[k] = f.result()
                done += parts[k][1] - parts[k][0]
                if bar is not None:
                    bar.update(parts[k][1] - parts[k][0])
                if on_chunk is not None:
                    on_chunk(done, n)
        if bar is not None:
            bar.close()
        return [row for part in out for row in (part or [])]
    return _run_dask(study, scheduler, chunk, retries, progress, on_chunk)


def _run_dask(study, scheduler, chunk, retries, progress, on_chunk) -> list[dict[str, Any]]:
    try:
        from dask.distributed import Client, as_completed as dask_completed
    except ImportError as e:  # pragma: no cover
        raise MannequinError(
            "a cluster study needs dask.distributed: pip install 'mannequin[study]'"
        ) from e
    own = not isinstance(scheduler, Client)
    client = Client(scheduler) if own else scheduler
    try:
        n = study.cases
        threads = max(1, sum(client.nthreads().values()))
        size = chunk or max(1, min(256, n // (4 * threads) or 1))
        parts = chunks(n, size)
        spec = study.resolved_json()
        # A fresh key per run (hash=False): a key shared with an earlier run of the same spec
        # would be released when that run's future is collected, under this run's chunks.
        spec_future = client.scatter(spec, broadcast=True, hash=False)
        futures = [
            client.submit(_run_chunk, spec_future, s, e, retries=retries, pure=False)
            for s, e in parts
        ]
        index = {f.key: k for k, f in enumerate(futures)}
        out: list[Optional[list[dict[str, Any]]]] = [None] * len(parts)
        bar = _progress(n, progress)
        done = 0
        for f in dask_completed(futures):
            k = index[f.key]
            out[k] = f.result()
            done += parts[k][1] - parts[k][0]
            if bar is not None:
                bar.update(parts[k][1] - parts[k][0])
            if on_chunk is not None:
                on_chunk(done, n)
        if bar is not None:
            bar.close()
        rows = [row for part in out for row in (part or [])]
        if len(rows) != n:  # pragma: no cover - every future either resolved or raised
            raise MannequinError(f"the cluster returned {len(rows)} of {n} cases")
        return rows
    finally:
        if own:
            client.close()


def run(study: Study, **options) -> "pandas.DataFrame":
    """Every case of ``study`` as a pandas DataFrame (the columns of ``mannequin study``'s
    CSV, one row per case in case order). Options as in :func:`run_rows`."""
    import pandas as pd

    rows = run_rows(study, **options)
    return pd.DataFrame.from_records(rows, columns=study.columns())


def accommodation(table: "pandas.DataFrame", study: Study) -> "pandas.DataFrame":
    """Per design point: its variables, the cases, how many converged, how many are
    accommodated and the fraction accommodated."""
    import pandas as pd

    names = list(study.variables)
    rows = []
    for p in range(study.design_points):
        at = table[table["design_point"] == p]
        cases = int(len(at))
        acc = int(at["accommodated"].sum())
        row = dict(zip(names, study.design(p)))
        row.update(
            design_point=p,
            cases=cases,
            converged=int((at["status"] == "Converged").sum()),
            accommodated=acc,
            fraction=acc / cases if cases else 0.0,
        )
        rows.append(row)
    return pd.DataFrame(rows, columns=["design_point", *names, "cases", "converged", "accommodated", "fraction"])


def _atomic(path: Union[str, os.PathLike], write) -> None:
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".mannequin-", dir=folder)
    os.close(fd)
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_table(
    table: "pandas.DataFrame",
    parquet: Union[None, str, os.PathLike] = None,
    csv: Union[None, str, os.PathLike] = None,
) -> None:
    """Writes the table as Parquet (through pyarrow) and/or CSV, each atomically (a crash
    leaves the old file or the new one, never half of one)."""
    if parquet is not None:
        _atomic(parquet, lambda p: table.to_parquet(p, engine="pyarrow", index=False))
    if csv is not None:
        _atomic(csv, lambda p: table.to_csv(p, index=False))


def plot_accommodation(
    summary: "pandas.DataFrame",
    study: Study,
    path: Union[str, os.PathLike],
    title: Optional[str] = None,
) -> None:
    """Draws the fraction of the population accommodated against the first design variable,
    one line per combination of the others, and saves it as a PNG (atomically)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(study.variables)
    if not names:
        raise MannequinError("a study without design variables has nothing to plot against")
    x, others = names[0], names[1:]
    fig, ax = plt.subplots(figsize=(8, 5), dpi=120)
    groups: Iterable = summary.groupby(others, sort=True) if others else [((), summary)]
    for key, g in groups:
        key = key if isinstance(key, tuple) else (key,)
        label = ", ".join(f"{n} = {v:g}" for n, v in zip(others, key)) or None
        g = g.sort_values(x)
        ax.plot(g[x], 100.0 * g["fraction"], marker="o", label=label)
    ax.set_xlabel(x)
    ax.set_ylabel("accommodated (%)")
    ax.set_ylim(0, 105)
    ax.grid(True, alpha=0.4)
    ax.set_title(title or f"Accommodation of {study.bodies} ANSUR II bodies")
    if others:
        ax.legend(loc="lower left")
    fig.tight_layout()
    _atomic(path, lambda p: fig.savefig(p, format="png"))
    plt.close(fig)
