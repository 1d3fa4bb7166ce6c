# One image for both processes: the companion and the fake vehicle (plant-bridge, JSBSim).
#   docker build -f docker/Dockerfile -t irmrac-companion .
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 MAVLINK20=1
WORKDIR /app
COPY pyproject.toml README.md ./
COPY companion ./companion
COPY plant_bridge ./plant_bridge
COPY mission ./mission
RUN pip install --no-cache-dir . && useradd --create-home --uid 1000 flyer
COPY mission/scenarios /app/scenarios
USER 1000
WORKDIR /home/flyer
# companion and plant-bridge are the two console scripts; compose picks one per service
CMD ["companion", "--help"]
