# scandet service image: docker build -f docker/Dockerfile -t scandet .
FROM python:3.11-slim-bookworm

# Open3D links libusb, GLVND's libGL/libEGL and libgomp.
RUN apt-get update \
    && apt-get install -y --no-install-recommends libusb-1.0-0 libgl1 libegl1 libgomp1 \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /opt/scandet
COPY pyproject.toml README.md ./
COPY app ./app
COPY models ./models
COPY workers ./workers
COPY migrations ./migrations
RUN pip install --no-cache-dir .

ENV SCANDET_DATA_DIR=/data
VOLUME ["/data"]
EXPOSE 8000
HEALTHCHECK CMD python -c "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/v1/health/live')"
CMD ["scandet", "serve", "--host", "0.0.0.0", "--port", "8000"]
