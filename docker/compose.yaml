# docker compose -f docker/compose.yaml up
# The API with its SQLite file and blob store on a named volume. The Dask scheduler and
# workers join this file with the first jobs that run on them (training, detection).
services:
  api:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    ports:
      - "127.0.0.1:8000:8000"
    environment:
      SCANDET_DATA_DIR: /data
    volumes:
      - scandet-data:/data
volumes:
  scandet-data:
