# disasm: API + scalable workers on Redis and PostgreSQL.
#   docker compose up -d --scale worker=3
# The API key of the first tenant comes from DISASM_API_KEY (set it in .env).
x-disasm-env: &disasm-env
  DISASM_DATABASE_URL: postgresql+psycopg://disasm:disasm@postgres:5432/disasm
  DISASM_BROKER_URL: redis://redis:6379/0
  DISASM_DATA_DIR: /data
  DISASM_API_KEY: ${DISASM_API_KEY:?set DISASM_API_KEY in .env}
  DISASM_LOG_LEVEL: INFO

services:
  postgres:
    image: postgres:15
    environment:
      POSTGRES_USER: disasm
      POSTGRES_PASSWORD: disasm
      POSTGRES_DB: disasm
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U disasm -d disasm"]
      interval: 5s
      timeout: 3s
      retries: 20

  redis:
    image: redis:7
    # No persistence on purpose: the database is the source of truth and the reconciler
    # re-sends jobs whose messages a Redis restart lost.
    command: ["redis-server", "--save", "", "--appendonly", "no"]
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 3s
      retries: 20

  migrate:
    build: .
    image: disasm:latest
    command: ["alembic", "upgrade", "head"]
    environment: *disasm-env
    depends_on:
      postgres:
        condition: service_healthy
    restart: "no"

  api:
    image: disasm:latest
    command: ["disasm", "api", "--host", "0.0.0.0", "--port", "8000"]
    environment: *disasm-env
    ports:
      - "8000:8000"
    volumes:
      - files:/data
    depends_on:
      migrate:
        condition: service_completed_successfully
      redis:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/readyz')"]
      interval: 10s
      timeout: 5s
      retries: 10

  worker:
    image: disasm:latest
    command: ["python", "-c", "from worker.main import run_worker; run_worker()"]
    environment:
      <<: *disasm-env
      DISASM_WORKER_CONCURRENCY: "2"
    volumes:
      - files:/data
    depends_on:
      migrate:
        condition: service_completed_successfully
      redis:
        condition: service_healthy
    deploy:
      replicas: 2
    # SIGTERM lets a worker finish its current job (warm shutdown) before it stops.
    stop_grace_period: 10m

volumes:
  pgdata:
  files:
