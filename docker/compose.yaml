# docker compose -f docker/compose.yaml up --scale worker=2
# The API, a Dask scheduler and its workers, all on one named volume mounted at /data:
# tasks take file paths, so every worker must see the data folder at the same path.
services:
  api:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: scandet
    ports:
      - "127.0.0.1:8000:8000"
    environment:
      SCANDET_DATA_DIR: /data
      SCANDET_DASK_SCHEDULER: tcp://scheduler:8786
    volumes:
      - scandet-data:/data
    depends_on:
      - scheduler
  scheduler:
    image: scandet
    command: ["dask", "scheduler", "--port", "8786", "--no-dashboard"]
  worker:
    image: scandet
    command: ["scandet", "worker", "tcp://scheduler:8786"]
    environment:
      SCANDET_DATA_DIR: /data
    volumes:
      - scandet-data:/data
    depends_on:
      - scheduler
volumes:
  scandet-data:
