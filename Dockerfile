# disasm service image: the API and the workers run the same image with different commands.

# The browser UI (/ui): built from ui/package-lock.json in a Node stage; only the static files
# reach the final image (vite writes them to ../app/ui_dist, see ui/vite.config.js).
FROM node:20.19-bookworm-slim AS ui
WORKDIR /src/ui
COPY ui/package.json ui/package-lock.json ./
RUN npm ci --no-audit --no-fund --loglevel=error
COPY ui ./
RUN npm run build

FROM python:3.11-slim-bookworm

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    DISASM_DATA_DIR=/data

# libgl/libglib: trimesh/embree/matplotlib runtime needs; no compilers in the final image.
RUN apt-get update \
 && apt-get install -y --no-install-recommends libgl1 libglib2.0-0 libgomp1 \
 && rm -rf /var/lib/apt/lists/*

WORKDIR /app
COPY pyproject.toml README.md ./
COPY planning_core ./planning_core
COPY app ./app
COPY --from=ui /src/app/ui_dist ./app/ui_dist
COPY worker ./worker
COPY disasm_cli ./disasm_cli
COPY disasm_client ./disasm_client
COPY migrations ./migrations
COPY alembic.ini ./
RUN pip install .

# The sequence and task levels' numba kernels: compiled once here (about 18 s of CPU) into a
# cache the containers load in 0.5 s, instead of on every container's first plan. numba uses
# a cache directory only where it can write, hence the chown below.
ENV NUMBA_CACHE_DIR=/var/cache/disasm/numba
RUN mkdir -p "$NUMBA_CACHE_DIR" && disasm sequence sample:fig3 > /dev/null

RUN useradd --create-home --uid 10001 disasm && mkdir -p /data && chown disasm /data \
 && chown -R disasm /var/cache/disasm
USER disasm
VOLUME ["/data"]
EXPOSE 8000

CMD ["disasm", "api", "--host", "0.0.0.0", "--port", "8000"]
