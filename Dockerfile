# One image for every dexlab service (api, gateway, worker, robot); the command picks the role.
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 PIP_NO_CACHE_DIR=1
RUN apt-get update && apt-get install -y --no-install-recommends build-essential curl \
    && rm -rf /var/lib/apt/lists/*
WORKDIR /app
COPY pyproject.toml README.md alembic.ini ./
COPY backend backend
COPY worker worker
COPY gateway gateway
COPY frontend frontend
COPY migrations migrations
RUN pip install --index-url https://download.pytorch.org/whl/cpu torch==2.13.0 \
    && pip install -e .
RUN useradd --create-home dexlab && mkdir -p /app/var && chown dexlab /app/var
USER dexlab
EXPOSE 8000 8765 8766
CMD ["dexlab", "up"]
