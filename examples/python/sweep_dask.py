"""A coop sweep on a Dask cluster: the runs of a sweep file (docs/sweeps.md) as Dask tasks, one
`coop.Sweep.run` each, joined into the results.csv `coop sweep` writes (equal apart from
wall_time_s).

    pip install ./crates/coop-py "dask[distributed]"
    python examples/python/sweep_dask.py examples/dual_two_link/sweep_bench.toml --out runs/sweep_dask
    python examples/python/sweep_dask.py SWEEP.toml --out DIR --scheduler tcp://host:8786   # your cluster

Without --scheduler it starts a local cluster of --workers processes (one thread each). Every
worker needs `coop` importable and the sweep's files at the same paths (a shared file system, as
with `coop sweep --shard` on Slurm). Runs whose DIR/runs/<run>/summary.json exists are not
skipped here: use a fresh --out, or `coop sweep` itself to resume.
"""

import argparse
import functools
import pathlib

from dask.distributed import Client, LocalCluster

import coop


@functools.lru_cache(maxsize=4)
def _sweep(path):
    # coop objects stay in the process that made them; each worker loads the sweep once.
    return coop.Sweep.load(path)


def run_one(sweep_file, run_id, out):
    """One run on a worker: its results.csv row."""
    return _sweep(sweep_file).run(run_id, pathlib.Path(out) / "runs" / run_id)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("sweep", help="sweep file (TOML)")
    p.add_argument("--out", required=True, help="output directory (results.csv, runs/<run>/summary.json)")
    p.add_argument("--scheduler", help="address of a running Dask scheduler (default: a local cluster)")
    p.add_argument("--workers", type=int, default=2, help="local cluster size (default 2)")
    a = p.parse_args(argv)
    sweep_file = str(pathlib.Path(a.sweep).resolve())
    out = pathlib.Path(a.out).resolve()
    sweep = coop.Sweep.load(sweep_file)  # checks every key before any task starts
    ids = sweep.run_ids
    if a.scheduler:
        client = Client(a.scheduler)
    else:
        cluster = LocalCluster(n_workers=a.workers, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
    with client:
        futures = client.map(run_one, [sweep_file] * len(ids), ids, [str(out)] * len(ids), pure=False)
        rows = client.gather(futures)
    sweep.write_results(out / "results.csv", rows)
    failed = sum(1 for r in rows if r[sweep.columns.index("ok")] != "true")
    print(f"{len(rows)} runs ({failed} not ok) -> {out / 'results.csv'}")


if __name__ == "__main__":
    main()
