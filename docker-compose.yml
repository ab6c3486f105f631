# Production-style stack: PostgreSQL + Redis, and dexlab's services from one image.
# Scale training with `docker compose up -d --scale worker=N`.
x-dexlab-env: &dexlab-env
  DEXLAB_DATABASE_URL: postgresql+psycopg://dexlab:${POSTGRES_PASSWORD:-dexlab}@postgres:5432/dexlab
  DEXLAB_BROKER_URL: redis://redis:6379/0
  DEXLAB_RESULT_BACKEND: redis://redis:6379/1
  DEXLAB_DATA_DIR: /data
  DEXLAB_SECRET_KEY: ${DEXLAB_SECRET_KEY:?set DEXLAB_SECRET_KEY to a long random string}
  DEXLAB_API_HOST: 0.0.0.0

services:
  postgres:
    image: postgres:16
    environment:
      POSTGRES_USER: dexlab
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:-dexlab}
      POSTGRES_DB: dexlab
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U dexlab -d dexlab"]
      interval: 5s
      timeout: 3s
      retries: 10

  redis:
    image: redis:7
    command: ["redis-server", "--appendonly", "yes"]
    volumes:
      - redisdata:/data
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 3s
      retries: 10

  migrate:
    build: .
    environment: *dexlab-env
    command: ["dexlab", "db", "upgrade"]
    depends_on:
      postgres:
        condition: service_healthy

  api:
    build: .
    environment: *dexlab-env
    command: ["uvicorn", "backend.api.main:app", "--host", "0.0.0.0", "--port", "8000"]
    ports:
      - "8000:8000"
    volumes:
      - artifacts:/data
    depends_on:
      migrate:
        condition: service_completed_successfully
      redis:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "curl", "-fsS", "http://127.0.0.1:8000/api/v1/health"]
      interval: 10s
      timeout: 5s
      retries: 5

  gateway:
    build: .
    environment: *dexlab-env
    command: ["dexlab", "gateway"]
    ports:
      - "8765:8765"
    depends_on:
      migrate:
        condition: service_completed_successfully
    healthcheck:
      test: ["CMD-SHELL", "python -c \"import socket; socket.create_connection(('127.0.0.1', 8765), 2)\""]
      interval: 10s
      timeout: 5s
      retries: 5

  robot:
    build: .
    environment: *dexlab-env
    command: ["dexlab", "robot", "--task", "bottle"]
    ports:
      - "8766:8766"
    depends_on:
      migrate:
        condition: service_completed_successfully
    healthcheck:
      test: ["CMD-SHELL", "python -c \"import socket; socket.create_connection(('127.0.0.1', 8766), 2)\""]
      interval: 10s
      timeout: 5s
      retries: 5

  worker:
    build: .
    environment: *dexlab-env
    command: ["dexlab", "worker", "--loglevel", "INFO"]
    volumes:
      - artifacts:/data
    depends_on:
      migrate:
        condition: service_completed_successfully
      redis:
        condition: service_healthy
    healthcheck:
      test: ["CMD-SHELL", "celery -A worker.celery_app inspect ping --timeout 5 | grep -q pong"]
      interval: 30s
      timeout: 10s
      retries: 3

volumes:
  pgdata:
  redisdata:
  artifacts:
