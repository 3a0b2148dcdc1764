# docker compose -f docker/compose.yaml up --build
# docker compose -f docker/compose.yaml --profile cuda up --build facing-cuda   # on an NVIDIA GPU
# One Facing service on port 8000, settings by environment, health from the image's HEALTHCHECK.
services:
  facing:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: facing:latest
    ports:
      - "8000:8000"
    environment:
      FACING_SERVER__LOG_FORMAT: json
      FACING_STREAM__MAX_STREAMS: "4"
      # FACING_SERVER__API_KEY: change-me
      # FACING_PLANNER__CAMERA: '{"fx": 525, "fy": 525, "cx": 320, "cy": 240, "height_m": 1.1, "pitch_rad": 0.1}'
    restart: unless-stopped
    deploy:
      resources:
        limits:
          cpus: "2"
          memory: 1g
  # The same service on an NVIDIA GPU (docker/Dockerfile.cuda), started only with --profile cuda.
  facing-cuda:
    profiles: ["cuda"]
    build:
      context: ..
      dockerfile: docker/Dockerfile.cuda
    image: facing:cuda
    ports:
      - "8000:8000"
    environment:
      FACING_SERVER__LOG_FORMAT: json
      FACING_STREAM__MAX_STREAMS: "4"
    restart: unless-stopped
    deploy:
      resources:
        reservations:
          devices:
            - driver: nvidia
              count: 1
              capabilities: [gpu]
