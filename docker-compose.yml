# The whole service on one Docker host: Redis (the broker), PostgreSQL (the archive's metadata), the
# HTTP API, the workers and the viewer. Arrays and tables live on the shared `data` volume.
#
#   docker compose up --build --scale worker=4
#   docker compose exec api sledyne apikey create alice      # a key for writing (X-API-Key)
#
# Workers on other machines join by pointing SLEDYNE_BROKER_URL and SLEDYNE_DATABASE_URL here and
# mounting the same array store at SLEDYNE_DATA_DIR (docs/service.md).
#
# The API and the viewer are published on this host's loopback only (plain HTTP, keys in a header):
# for a shared deployment put a TLS reverse proxy in front and set SLEDYNE_ALLOWED_HOSTS and
# SLEDYNE_CORS_ORIGINS to its name (docs/service.md, "A shared deployment: TLS in front").

x-sledyne: &sledyne
  build: .
  image: sledyne:latest
  restart: unless-stopped
  environment: &sledyne-env
    SLEDYNE_DATA_DIR: /data
    SLEDYNE_DATABASE_URL: postgresql://sledyne:sledyne@postgres:5432/sledyne
    SLEDYNE_BROKER_URL: redis://redis:6379/0
  volumes:
    - data:/data
  depends_on:
    redis:
      condition: service_healthy
    postgres:
      condition: service_healthy

services:
  redis:
    image: redis:7
    # Persistence (append-only file, fsync every second) so queued messages survive a restart, and
    # noeviction: under memory pressure Redis must refuse writes, never drop the queue's keys.
    command: ["redis-server", "--appendonly", "yes", "--appendfsync", "everysec", "--maxmemory-policy", "noeviction"]
    volumes:
      - redis:/data
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 3s
      retries: 10
    restart: unless-stopped

  postgres:
    image: postgres:16
    environment:
      POSTGRES_USER: sledyne
      POSTGRES_PASSWORD: sledyne
      POSTGRES_DB: sledyne
    volumes:
      - postgres:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U sledyne -d sledyne"]
      interval: 5s
      timeout: 3s
      retries: 10
    restart: unless-stopped

  api:
    <<: *sledyne
    command: ["sledyne", "serve", "--host", "0.0.0.0", "--port", "8000", "--workers", "2", "--no-viewer"]
    environment:
      <<: *sledyne-env
      # The names the API answers to: loopback (the published port, the health check) and "api" (the
      # viewer's container calls it so). Add the proxy's public name for a shared deployment.
      SLEDYNE_ALLOWED_HOSTS: "127.0.0.1,localhost,::1,api"
    ports:
      - "127.0.0.1:8000:8000"  # this host only; a TLS proxy publishes it further
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/api/v1/health', timeout=3)"]
      interval: 10s
      timeout: 5s
      retries: 6

  # Scalable: no container name, no published port (`docker compose up --scale worker=N`).
  worker:
    <<: *sledyne
    command: ["sledyne", "worker", "--loglevel", "info"]
    # Give running chunks time to finish and their messages time to be requeued on `docker compose stop`.
    stop_grace_period: 60s
    healthcheck:
      test: ["CMD-SHELL", "celery -A worker.celery_app inspect ping -d sledyne@$$HOSTNAME --timeout 5 | grep -q pong"]
      interval: 30s
      timeout: 10s
      retries: 3

  viewer:
    <<: *sledyne
    command: ["sledyne", "view", "--host", "0.0.0.0", "--port", "8080", "--api", "http://api:8000"]
    ports:
      - "127.0.0.1:8080:8080"  # this host only, like the API
    depends_on:
      api:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "-c", "import socket; socket.create_connection(('127.0.0.1', 8080), 3)"]
      interval: 10s
      timeout: 5s
      retries: 6

volumes:
  data:
  redis:
  postgres:
