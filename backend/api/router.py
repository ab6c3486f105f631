"""Includes every resource router under /api/v1."""

from fastapi import APIRouter

from backend.api.routes import datasets, episodes, evaluations, health, metrics, policies, robots, runs, teleop, tokens

api_router = APIRouter()
api_router.include_router(health.router)
api_router.include_router(datasets.router)
api_router.include_router(episodes.router)
api_router.include_router(runs.router)
api_router.include_router(metrics.router)
api_router.include_router(evaluations.router)
api_router.include_router(policies.router)
api_router.include_router(robots.router)
api_router.include_router(teleop.router)
api_router.include_router(tokens.router)
