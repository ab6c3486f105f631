"""Services behind the REST API: metric downsampling, policy artifacts, robot client, deployments."""
