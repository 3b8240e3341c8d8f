# Showlab with PostgreSQL and any number of grading workers (docs/workers.md):
#   docker compose up -d --build                 # db, server, one worker
#   docker compose up -d --scale worker=4        # four workers
#   docker compose exec server showlab admin create-user ...
# Settings are SHOWLAB_* environment variables (docs/server.md); the ones shared by the server
# and the workers are in x-showlab. Put secrets in a .env file beside this one.

x-showlab: &showlab
  # the same database and queue for the server and every worker
  SHOWLAB_DATABASE_URL: postgresql+psycopg://showlab:${POSTGRES_PASSWORD:-showlab}@db:5432/showlab
  SHOWLAB_QUEUE: procrastinate
  # the artefacts (recordings, reports, output): one volume the server and the workers share
  SHOWLAB_DATA_DIR: /var/lib/showlab
  SHOWLAB_WORKER_HEARTBEAT_S: "10"
  SHOWLAB_WORKER_STALLED_S: "30"

services:
  db:
    image: postgres:15
    environment:
      POSTGRES_USER: showlab
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:-showlab}
      POSTGRES_DB: showlab
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U showlab -d showlab"]
      interval: 5s
      timeout: 5s
      retries: 10
    restart: unless-stopped

  server:
    build: .
    image: showlab:latest
    command: ["showlab", "serve", "--host", "0.0.0.0", "--port", "8000"]
    environment:
      <<: *showlab
      SHOWLAB_DEMO: ${SHOWLAB_DEMO:-0}
      SHOWLAB_COOKIE_SECURE: auto
    ports:
      - "8000:8000"
    volumes:
      - showlab-data:/var/lib/showlab
    depends_on:
      db:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "-c",
             "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/api/v1/healthz', timeout=3)"]
      interval: 10s
      timeout: 5s
      retries: 6
      start_period: 20s
    restart: unless-stopped

  worker:
    build: .
    image: showlab:latest
    command: ["showlab", "worker", "--concurrency", "1", "--mode", "auto"]
    environment:
      <<: *showlab
    volumes:
      - showlab-data:/var/lib/showlab
    depends_on:
      db:
        condition: service_healthy
      server:
        condition: service_healthy
    # bubblewrap needs user, pid and mount namespaces and a fresh /proc inside the container:
    # Docker's default seccomp and AppArmor profiles and its masked /proc paths forbid them.
    # Without these three the sandbox falls back to accounts + rlimits + seccomp (logged at
    # start; `--mode bubblewrap` refuses to grade instead). Never `privileged: true`.
    security_opt:
      - seccomp=unconfined
      - apparmor=unconfined
      - systempaths=unconfined
    # SIGTERM lets a worker finish the run it holds (at most the assignment's time limit)
    stop_grace_period: 2m
    restart: unless-stopped

volumes:
  pgdata:
  showlab-data:
