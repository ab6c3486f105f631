"""`python -m backend.cli` runs the dexlab command."""

from backend.cli.main import main

main()
