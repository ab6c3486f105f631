"""Teleop links: a short-lived write token for opening the /teleop page on a headset."""

from __future__ import annotations

from datetime import datetime

from pydantic import BaseModel, Field


class TeleopLinkCreate(BaseModel):
    base_url: str = Field(pattern=r"^https?://[A-Za-z0-9.\-\[\]:]+/?$", max_length=200,
                          description="Where the headset reaches this API, e.g. https://192.168.1.20:8000.")
    ttl_minutes: int = Field(default=120, ge=1, le=24 * 60, description="How long the link's token is valid.")


class TeleopLinkPublic(BaseModel):
    token: str = Field(description="A write-scope token that expires at `expires_at` (shown once).")
    expires_at: datetime
    url: str = Field(description="The teleop page with the token in its fragment (which browsers never send).")
    qr_svg: str = Field(description="The same URL as a QR code (SVG), for the headset's camera.")
