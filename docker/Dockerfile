# One image for both processes: the companion and the fake vehicle (plant-bridge, JSBSim).
#   docker build -f docker/Dockerfile -t irmrac-companion .
# Installed from uv.lock: the base (what flies on the aircraft) and the sim extra.
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 MAVLINK20=1 \
    UV_PROJECT_ENVIRONMENT=/opt/venv PATH=/opt/venv/bin:$PATH
WORKDIR /app
COPY pyproject.toml uv.lock README.md ./
COPY companion ./companion
COPY plant_bridge ./plant_bridge
COPY mission ./mission
# uv's version: UV_VERSION in the Makefile
RUN pip install --no-cache-dir uv==0.13.15 \
    && uv sync --locked --extra sim --no-editable --no-cache \
    && useradd --create-home --uid 1000 flyer
COPY mission/scenarios /app/scenarios
USER 1000
WORKDIR /home/flyer
# companion and plant-bridge are the two console scripts; compose picks one per service
CMD ["companion", "--help"]
