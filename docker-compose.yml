# ascent scaled out: the API, one queue worker submitting runs to a Dask cluster, PostgreSQL.
#   ASCENT_API_TOKEN=... docker compose up --build --scale dask-worker=4
# The worker (alone) writes the database and the MCAP files of the shared data volume; the
# Dask workers only compute and return results. See README "Running on a cluster".
# The compiled code (ASCENT_CACHE_DIR) lives on the named volume ascent-cache, shared by every
# service that flies or builds, so it is built once and survives container restarts.
x-cache-env: &cache-env
  ASCENT_CACHE_DIR: /cache
x-ascent-env: &ascent-env
  <<: *cache-env
  ASCENT_DATABASE_URL: postgresql+psycopg://ascent:${POSTGRES_PASSWORD:-ascent}@postgres:5432/ascent
  ASCENT_DATA_DIR: /data

services:
  postgres:
    image: postgres:16
    environment:
      POSTGRES_USER: ascent
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:-ascent}
      POSTGRES_DB: ascent
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD", "pg_isready", "-U", "ascent", "-d", "ascent"]
      interval: 5s
      timeout: 5s
      retries: 10

  api:
    build: .
    image: ascent:latest
    command: ["ascent", "serve", "--host", "0.0.0.0", "--port", "8000"]
    environment:
      <<: *ascent-env
      ASCENT_API_TOKEN: ${ASCENT_API_TOKEN:?set ASCENT_API_TOKEN (the API's bearer token)}
    ports:
      - "8000:8000"
    volumes:
      - ascent-data:/data
      - ascent-cache:/cache
    depends_on:
      postgres:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request as u; u.urlopen('http://127.0.0.1:8000/healthz', timeout=3)"]
      interval: 10s
      timeout: 5s
      retries: 12
    restart: unless-stopped

  worker:
    image: ascent:latest
    command: ["ascent", "worker", "--executor", "dask://dask-scheduler:8786"]
    environment:
      <<: *ascent-env
    volumes:
      - ascent-data:/data
      - ascent-cache:/cache  # it builds the compiled code at start (seconds when cached)
    depends_on:
      api:  # the API has migrated the schema by the time it is healthy
        condition: service_healthy
      dask-scheduler:
        condition: service_healthy
    # no health check: a worker that stops heartbeating loses its leases, and its runs are
    # re-queued for the next one
    restart: unless-stopped

  dask-scheduler:
    image: ascent:latest
    command: ["dask", "scheduler", "--port", "8786", "--dashboard-address", ":8787"]
    environment:
      # a task goes to a worker only when it has a free thread (run timeouts count from submit)
      DASK_DISTRIBUTED__SCHEDULER__WORKER_SATURATION: "1.0"
    ports:
      - "8787:8787"  # the Dask dashboard
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request as u; u.urlopen('http://127.0.0.1:8787/health', timeout=3)"]
      interval: 5s
      timeout: 5s
      retries: 12
    restart: unless-stopped

  dask-worker:  # scalable: docker compose up --scale dask-worker=N
    image: ascent:latest
    command: ["dask", "worker", "tcp://dask-scheduler:8786", "--nthreads", "1",
              "--dashboard-address", ":8789"]
    environment:
      <<: *cache-env
      # numpy's dispatch capped at AVX2, as `import sim_core` does (docs/how-to/cluster.md):
      # `dask worker` imports numpy before any task
      NPY_DISABLE_CPU_FEATURES: "X86_V4 AVX512F AVX512CD AVX512_KNL AVX512_KNM AVX512_SKX AVX512_CLX AVX512_CNL AVX512_ICL AVX512_SPR"
    volumes:
      - ascent-cache:/cache  # the compiled code, shared with the other services
    depends_on:
      dask-scheduler:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request as u; u.urlopen('http://127.0.0.1:8789/health', timeout=3)"]
      interval: 10s
      timeout: 5s
      retries: 6
    restart: unless-stopped

volumes:
  pgdata:
  ascent-data:
  ascent-cache:
