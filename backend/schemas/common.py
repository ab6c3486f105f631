"""Schemas shared by every resource."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict


class ORMModel(BaseModel):
    """Base of response schemas read from SQLAlchemy rows."""

    model_config = ConfigDict(from_attributes=True)


class Message(BaseModel):
    """A short acknowledgement."""

    message: str
