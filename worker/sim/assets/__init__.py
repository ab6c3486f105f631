"""Generated robot and object assets (see build_assets.py)."""

from pathlib import Path

ASSET_DIR = Path(__file__).resolve().parent
ROBOT_URDF = ASSET_DIR / "dexarm.urdf"
BALL_MESH = ASSET_DIR / "ball.vtk"
