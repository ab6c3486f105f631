"""The `dexlab` command: one entry point for every job a user runs."""

from __future__ import annotations

import importlib
import sys

import typer

from backend.errors import ConfigError

# Each module adds its commands with `register(app)`; imports stay lazy inside the commands.
COMMAND_MODULES = (
    "backend.cli.core",
    "backend.cli.training",
    "backend.cli.demos",
    "backend.cli.bench",
    "backend.cli.teleop",
    "backend.cli.episodes",
)

app = typer.Typer(name="dexlab", help="dexlab: AR demonstrations -> dexterous grasping policies.",
                  no_args_is_help=True, add_completion=False, pretty_exceptions_enable=False)


def _register_all() -> None:
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(app)


def main() -> None:
    """Console entry point: runs the command, turning configuration errors into one clear line."""
    try:
        app()
    except ConfigError as exc:
        typer.secho(f"error: {exc}", fg=typer.colors.RED, err=True)
        sys.exit(2)


_register_all()
