"""AR teleop gateway: WebSocket protocol, recording, retargeting and the simulated headset."""
