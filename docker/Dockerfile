# Facing service image: runtime dependencies only (no torch), the bundled model inside.
#   docker build -f docker/Dockerfile -t facing .
#   docker run --rm -p 8000:8000 facing
# BASE_IMAGE lets an offline builder use a locally made Debian + Python base.
ARG BASE_IMAGE=python:3.11-slim
FROM ${BASE_IMAGE}

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    FACING_HOST=0.0.0.0 \
    FACING_PORT=8000

WORKDIR /opt/facing
COPY pyproject.toml README.md requirements-lock.txt ./
COPY docker/pip-install.sh ./docker/
COPY facing ./facing
COPY core ./core
COPY model ./model
COPY service ./service
COPY client ./client
# Every version from the lock, the build's own setuptools included (pip's build environment reads
# PIP_CONSTRAINT too); a failure ends with its cause.
RUN PIP_CONSTRAINT=/opt/facing/requirements-lock.txt bash docker/pip-install.sh . \
    && useradd --system --uid 10001 --no-create-home facing

# Run from an empty directory so the installed package, not the copied source, is imported.
WORKDIR /srv
USER 10001
EXPOSE 8000
HEALTHCHECK --interval=10s --timeout=3s --start-period=30s --retries=3 \
    CMD ["python", "-m", "facing.service.healthcheck"]
CMD ["python", "-m", "facing.service"]
