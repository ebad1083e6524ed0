# One image for the API, the queue worker, the Dask scheduler and the Dask workers (the Dask
# workers unpickle our task functions: they need the same package and versions).
FROM python:3.11-slim
# a C compiler: CasADi's generated code for the time loop and the NLPs is compiled on first use
RUN apt-get update \
    && apt-get install -y --no-install-recommends gcc libc6-dev \
    && rm -rf /var/lib/apt/lists/*
WORKDIR /app
COPY pyproject.toml README.md alembic.ini ./
COPY migrations ./migrations
COPY sim_core ./sim_core
COPY worker ./worker
COPY service ./service
# editable: worker.db finds alembic.ini and migrations/ next to the packages, in /app
RUN pip install --no-cache-dir -e .
ENV PYTHONUNBUFFERED=1
EXPOSE 8000 8786 8787
CMD ["ascent", "--help"]
