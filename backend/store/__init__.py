"""Data access helpers shared by the API, the gateway and the workers."""
