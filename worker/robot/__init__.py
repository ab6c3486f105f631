"""Robot endpoint: the simulated robot (or a real robot's driver) behind ws://HOST:8766/v1/robot."""
