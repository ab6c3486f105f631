"""Celery workers: the job queue app, training and evaluation jobs, simulation, learning, robot endpoint."""
