"""Pydantic request and response schemas of the REST API, one module per resource."""
