# drivetune on one Docker host: PostgreSQL, a one-shot migration, the API and scalable workers.
#
#   export DRIVETUNE_API_TOKEN=$(openssl rand -hex 32) POSTGRES_PASSWORD=$(openssl rand -hex 24)
#   docker compose up -d --build --scale worker=4
#
# Only the API's port is published (on 127.0.0.1 unless DRIVETUNE_API_BIND says otherwise; put
# a TLS proxy in front for other machines). docs/deployment.md explains every knob.
name: drivetune

x-drivetune-image: &drivetune-image
  image: drivetune:0.1.0
  build:
    context: .
  init: true
  volumes:
    - numba-cache:/var/cache/drivetune/numba

x-drivetune-env: &drivetune-env
  DRIVETUNE_DATABASE_URL: postgresql+psycopg://drivetune@postgres:5432/drivetune
  PGPASSWORD: "${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD (see docs/deployment.md)}"
  PGCONNECT_TIMEOUT: "10"
  DRIVETUNE_LEASE_SECONDS: "${DRIVETUNE_LEASE_SECONDS:-60}"
  DRIVETUNE_HEARTBEAT_SECONDS: "${DRIVETUNE_HEARTBEAT_SECONDS:-5}"
  DRIVETUNE_MAX_ATTEMPTS: "${DRIVETUNE_MAX_ATTEMPTS:-3}"

services:
  postgres:
    image: postgres:15.20-bookworm
    environment:
      POSTGRES_USER: drivetune
      POSTGRES_DB: drivetune
      POSTGRES_PASSWORD: "${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD (see docs/deployment.md)}"
    volumes:
      - postgres-data:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD", "pg_isready", "--username", "drivetune", "--dbname", "drivetune"]
      interval: 5s
      timeout: 5s
      retries: 12
      start_period: 10s
    restart: unless-stopped

  migrate:
    <<: *drivetune-image
    command: ["drivetune", "migrate"]
    environment:
      <<: *drivetune-env
    depends_on:
      postgres:
        condition: service_healthy
    restart: "no"

  api:
    <<: *drivetune-image
    command: ["drivetune", "serve", "--host", "0.0.0.0", "--port", "8000", "--workers", "0"]
    environment:
      <<: *drivetune-env
      DRIVETUNE_API_TOKEN: "${DRIVETUNE_API_TOKEN:?set DRIVETUNE_API_TOKEN, the bearer token writes need}"
      DRIVETUNE_ALLOWED_HOSTS: "${DRIVETUNE_ALLOWED_HOSTS:-}"  # empty: loopback names only
    ports:
      - "${DRIVETUNE_API_BIND:-127.0.0.1}:${DRIVETUNE_API_PORT:-8000}:8000"
    healthcheck:
      test:
        - CMD
        - python
        - -c
        - "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/readyz', timeout=4)"
      interval: 10s
      timeout: 5s
      retries: 6
      start_period: 20s
    depends_on:
      postgres:
        condition: service_healthy
      migrate:
        condition: service_completed_successfully
    restart: unless-stopped

  worker:
    <<: *drivetune-image
    command: ["drivetune", "worker"]
    environment:
      <<: *drivetune-env
    # SIGTERM: the worker stops claiming, ends its current chunk of work (well under a second of
    # a core) and releases its run back to the queue, or finishes the final evaluation it is in
    # (~2 s of a core at the longest horizon) and stores it (docs/deployment.md, Stopping work).
    stop_grace_period: 30s
    depends_on:
      postgres:
        condition: service_healthy
      migrate:
        condition: service_completed_successfully
    restart: unless-stopped

volumes:
  postgres-data:
  numba-cache:
