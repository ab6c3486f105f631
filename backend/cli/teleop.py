"""Teleop commands: `gateway`, `robot` (the simulated robot endpoint) and `sim-headset`."""

from __future__ import annotations

import typer

from backend.errors import ConfigError


def register(app: typer.Typer) -> None:
    """Add the teleop commands to `app`."""
    app.command("gateway")(gateway)
    app.command("robot")(robot)
    app.command("sim-headset")(sim_headset)


def gateway(host: str = typer.Option("", help="Bind address (default DEXLAB_API_HOST)."),
            port: int = typer.Option(0, help="Port (default DEXLAB_GATEWAY_PORT)."),
            workers: int = typer.Option(0, "--workers", min=0, max=64,
                                        help="Gateway processes sharing the port (SO_REUSEPORT); "
                                             "default DEXLAB_GATEWAY_WORKERS (0: one per CPU core, at most 4).")
            ) -> None:
    """Serve the AR teleop protocol at ws://HOST:PORT/v1/teleop (wss with DEXLAB_TLS_*) until Ctrl-C / SIGTERM."""
    from backend.config import get_settings
    from backend.db.engine import check_database, get_engine
    from backend.tls import server_context
    from worker.preflight import check_port_free

    settings = get_settings()
    host, port = host or settings.api_host, port or settings.gateway_port
    check_database(get_engine())
    check_port_free(host, port, "gateway_port")
    server_context(settings)  # a bad DEXLAB_TLS_* fails here, in one line, before any worker starts
    from gateway.server import run

    raise typer.Exit(run(host, port, workers or settings.resolved_gateway_workers()))


def robot(task: str = typer.Option("bottle", "--task", help="Simulation task the robot stands in front of."),
          host: str = typer.Option("", help="Bind address (default DEXLAB_API_HOST)."),
          port: int = typer.Option(0, help="Port (default DEXLAB_ROBOT_PORT).")) -> None:
    """Serve a simulated robot at ws://HOST:PORT/v1/robot (commands, state, policy evaluation)."""
    from backend.config import get_settings
    from backend.db.engine import check_database, get_engine
    from worker.preflight import check_port_free

    settings = get_settings()
    host, port = host or settings.api_host, port or settings.robot_port
    import worker.sim

    if task not in worker.sim.TASKS:
        raise ConfigError("robot_task", f"unknown task {task!r}", f"Choose one of {', '.join(worker.sim.TASKS)}.")
    check_database(get_engine())
    check_port_free(host, port, "robot_port")
    from worker.robot.server import run

    raise typer.Exit(run(host, port, task))


def sim_headset(
    task: str = typer.Option("bottle", "--task", help="Simulation task to demonstrate."),
    dataset: str = typer.Option(..., "--dataset", help="Dataset the episodes are recorded into."),
    episodes: int = typer.Option(15, "--episodes", min=1, help="Episodes to record."),
    rate: float = typer.Option(60.0, "--rate", min=1.0, max=240.0, help="Hand frames per second."),
    token: str = typer.Option("", "--token", help="Write-scope token (default DEXLAB_TOKEN)."),
    url: str = typer.Option("", "--url", help="Gateway base URL (default DEXLAB_GATEWAY_URL)."),
    fast: bool = typer.Option(False, "--fast", help="Lock-step: one control step per frame, as fast as possible."),
    jitter: float = typer.Option(0.0, "--jitter", min=0.0, help="Random send delay up to this many ms."),
    drop: float = typer.Option(0.0, "--drop", min=0.0, max=1.0, help="Probability a frame is lost."),
    tracking_loss: float = typer.Option(0.0, "--tracking-loss", min=0.0, help="Tracking-loss bursts per second."),
    reorder: float = typer.Option(0.0, "--reorder", min=0.0, max=1.0, help="Probability a frame is sent late."),
    encoding: str = typer.Option("msgpack", "--encoding", help="msgpack (binary frames) or json (text)."),
    seed: int = typer.Option(0, "--seed", help="Seed of the episodes and the fault model."),
    spread: bool = typer.Option(False, "--spread", help="Object placements spread over the workspace, as an "
                                "operator told to vary them would (default: random placements)."),
) -> None:
    """Stream the scripted expert's hands to the gateway like a headset would, and label each episode."""
    import asyncio

    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
    from websockets.exceptions import InvalidStatus, WebSocketException

    from backend.config import get_settings
    from gateway.headset import Faults, GatewayClosed, Headset, HeadsetOptions

    settings = get_settings()
    raw = token or (settings.token.get_secret_value() if settings.token else "")
    if not raw:
        raise ConfigError("token", "no token given", "Pass --token or set DEXLAB_TOKEN (dexlab token create "
                          "--scope write).")
    if encoding not in ("msgpack", "json"):
        raise ConfigError("encoding", f"unknown encoding {encoding!r}", "Use msgpack or json.")
    base = url or settings.resolved_gateway_url()
    opts = HeadsetOptions(url=base, token=raw, task=task, dataset=dataset, episodes=episodes, rate_hz=rate,
                          fast=fast, seed=seed, spread=spread, encoding=encoding,
                          faults=Faults(jitter_s=jitter / 1000, drop=drop, reorder=reorder,
                                        tracking_loss=tracking_loss))
    with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                  TextColumn("{task.fields[ok]} ok"), TimeElapsedColumn()) as bar:
        handle = bar.add_task(f"{task} -> {dataset}", total=episodes, ok=0)

        def on_episode(result) -> None:  # noqa: ANN001
            bar.update(handle, advance=1, ok=bar.tasks[handle].fields["ok"] + int(result.success))

        try:
            summary = asyncio.run(Headset(opts, on_episode).run())
        except GatewayClosed as exc:
            saved = int(bar.tasks[handle].completed)
            kept = f"; the {saved} episodes saved before it are kept" if saved else ""
            typer.echo(f"error: {exc}{kept} (the gateway log says more)", err=True)
            raise typer.Exit(1) from exc
        except (OSError, InvalidStatus, WebSocketException) as exc:
            raise ConfigError("gateway_url", f"cannot talk to the gateway at {base} ({exc})",
                              "Start it with `dexlab up` or `dexlab gateway`, or set DEXLAB_GATEWAY_URL.") from exc
    ok = sum(r.success for r in summary.results)
    typer.echo(f"recorded {len(summary.results)} episodes into {dataset!r}: {ok} succeeded "
               f"({100 * summary.success_rate:.0f}%), {summary.frames_sent} frames in {summary.seconds:.1f} s")
    if summary.errors:
        typer.echo("gateway reported: " + ", ".join(f"{k} x{v}" for k, v in sorted(summary.errors.items())))
    if summary.frames_dropped or summary.frames_shed:
        typer.echo(f"gateway behind: it dropped {summary.frames_dropped} frames; {summary.frames_shed} tracking "
                   "frames were not sent (flow control)")
