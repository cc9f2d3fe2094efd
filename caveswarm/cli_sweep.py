"""`caveswarm sweep` and `caveswarm report`: run a sweep file into a results database, read it.

Registered in the main group by `caveswarm.cli`; `python -m caveswarm.cli_sweep` is the main
command with these two added (for use before they are registered).
"""

from __future__ import annotations

from pathlib import Path

import click

from caveswarm.outputs import atomic_write, check_output


def _csv(value: str | None) -> list[str] | None:
    if value is None:
        return None
    return [v.strip() for v in value.split(",") if v.strip()]


@click.command("sweep")
@click.argument("file", type=click.Path(dir_okay=False, path_type=Path))
@click.option(
    "--workers",
    type=int,
    default=None,
    help="worker processes (local) or tasks at once (ray); default: all cores",
)
@click.option(
    "--backend",
    default="local",
    show_default=True,
    help="local (a process pool) or ray (Ray tasks)",
)
@click.option(
    "--address",
    default=None,
    help="Ray cluster address (e.g. ray://head:10001 or auto); default: a local one",
)
@click.option(
    "--db",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="results database; default: results/<sweep file name>.db",
)
@click.option("--limit", type=int, default=None, help="run at most N of the pending runs")
@click.option(
    "--run",
    "run_target",
    default=None,
    help="run function module:function instead of the sweep file's",
)
@click.option("--retry-failed", is_flag=True, help="run again the runs recorded as failed")
@click.option(
    "--list",
    "list_only",
    is_flag=True,
    help="print the runs (key, parameters, seed, stored status) and stop",
)
@click.option("--quiet", is_flag=True, help="no progress bar")
def sweep_cmd(
    file: Path,
    workers: int | None,
    backend: str,
    address: str | None,
    db: Path | None,
    limit: int | None,
    run_target: str | None,
    retry_failed: bool,
    list_only: bool,
    quiet: bool,
) -> None:
    """Run the sweep FILE; runs already in the database are skipped (resume by rerunning)."""
    from caveswarm.sweep.grid import load_sweep, with_run
    from caveswarm.sweep.runner import check_options, resolve_target, run_sweep
    from caveswarm.sweep.store import Store

    sweep = load_sweep(file)
    if run_target is not None:
        sweep = with_run(sweep, run_target)
    default_db = db is None
    db = Path("results") / f"{file.stem}.db" if db is None else db
    if list_only:
        statuses = {}
        if db.is_file():
            with Store(db, readonly=True) as store:
                statuses = store.statuses()
        for run in sweep.runs():
            params = " ".join(f"{k}={_short(v)}" for k, v in run.params.items())
            click.echo(
                f"{run.index:>5} {run.key} seed={run.seed} {params} "
                f"[{statuses.get(run.key, 'pending')}]"
            )
        return
    check_options(backend, workers, limit, address)
    resolve_target(sweep.run)  # importable, before anything is created
    if default_db:
        db.parent.mkdir(exist_ok=True)
    check_output(db, "--db")
    s = run_sweep(
        sweep,
        db,
        workers=workers,
        backend=backend,
        address=address,
        limit=limit,
        retry_failed=retry_failed,
        progress=not quiet,
    )
    left = s.total - s.skipped - s.ran
    click.echo(
        f"{s.name}: {s.total} runs; {s.skipped} already stored, {s.ok} ok, {s.failed} failed"
        f"{f', {left} left (--limit)' if left else ''} in {s.wall_s:.1f} s; results in {db}"
    )
    for index, message in s.errors[:5]:
        click.echo(f"  run {index} failed: {message}", err=True)
    if len(s.errors) > 5:
        click.echo(f"  ... and {len(s.errors) - 5} more failed runs", err=True)


@click.command("report")
@click.argument("results", type=click.Path(dir_okay=False, path_type=Path))
@click.option(
    "--table",
    "table_",
    default=None,
    help="metrics to tabulate, comma-separated (aliases: time, coverage), or "
    "'table4' for the paper's Table 4 layout; default: the sweep's metrics",
)
@click.option(
    "--group-by",
    default=None,
    help="parameters to group by, comma-separated; default: the sweep's parameters",
)
@click.option(
    "--format", "fmt", default="markdown", show_default=True, help="markdown, csv or json"
)
@click.option(
    "-o",
    "--output",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="write the table to this file instead of stdout",
)
@click.option(
    "--plot",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="draw the standard figures that apply to this sweep (.png .pdf .svg)",
)
@click.option("--failures", is_flag=True, help="list the failed runs and their errors")
def report_cmd(
    results: Path,
    table_: str | None,
    group_by: str | None,
    fmt: str,
    output: Path | None,
    plot: Path | None,
    failures: bool,
) -> None:
    """Tables and figures from a sweep's RESULTS database (replicates: mean ± spread)."""
    from caveswarm.sweep import report

    if output is not None:
        check_output(output, "--output")
    if plot is not None:
        check_output(plot, "--plot", suffixes=(".png", ".pdf", ".svg"))
    text = report.table(results, metrics=_csv(table_), group_by=_csv(group_by), fmt=fmt)
    if output is not None:
        atomic_write(output, lambda tmp: tmp.write_text(text), "--output")
        click.echo(f"wrote {output}")
    else:
        click.echo(text, nl=False)
    if failures:
        _, records = report.load(results)
        for r in records:
            if r.status == "failed":
                first = (r.error or "").splitlines()[0] if r.error else ""
                click.echo(f"run {r.index} ({r.key}) seed={r.seed} {r.params}: {first}")
    if plot is not None:
        from caveswarm.sweep.figures import standard_figures

        names = standard_figures(results, plot)
        click.echo(f"wrote {plot} ({', '.join(names)})")


def _short(value: object) -> str:
    text = str(value)
    return text if len(text) <= 40 else text[:37] + "..."


if __name__ == "__main__":  # pragma: no cover - until caveswarm.cli registers these
    from caveswarm.cli import cli, main

    for command in (sweep_cmd, report_cmd):
        if command.name not in cli.commands:
            cli.add_command(command)
    main()
