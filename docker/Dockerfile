# Facing service image: runtime dependencies only (no torch), the bundled model inside.
#   docker build -f docker/Dockerfile -t facing .
#   docker run --rm -p 8000:8000 facing
# BASE_IMAGE lets an offline builder use a locally made Debian + Python base.
ARG BASE_IMAGE=python:3.11-slim

# The package is built and installed, with every dependency from the lock, into a venv that the
# image then copies whole: the source roots stay in this stage.
FROM ${BASE_IMAGE} AS install
ENV PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1
WORKDIR /src
# The build context less what .dockerignore leaves out (tests, docs, scripts, venvs, git).
COPY . .
# Every version from the lock, the build's own setuptools included (pip's build environment reads
# PIP_CONSTRAINT too); a failure ends with its cause.
RUN python -m venv /opt/facing \
    && PATH=/opt/facing/bin:$PATH PIP_CONSTRAINT=/src/requirements-lock.txt bash docker/pip-install.sh .

FROM ${BASE_IMAGE}
ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PATH=/opt/facing/bin:$PATH \
    FACING_SERVER__HOST=0.0.0.0 \
    FACING_SERVER__PORT=8000
COPY --from=install /opt/facing /opt/facing
RUN useradd --system --uid 10001 --no-create-home facing

# An empty working directory: the installed package is all there is to import.
WORKDIR /srv
USER 10001
EXPOSE 8000
HEALTHCHECK --interval=10s --timeout=3s --start-period=30s --retries=3 \
    CMD ["python", "-m", "facing.service.healthcheck"]
CMD ["python", "-m", "facing.service"]
