# One coordinator (database on a named volume) and N workers on one Docker host or a
# Docker network. From the repository root:
#
#   docker compose -p perch -f deploy/compose/compose.yaml up -d --build
#   docker compose -f deploy/compose/compose.yaml up -d --scale worker=8   # more workers
#   docker compose -f deploy/compose/compose.yaml run --rm client perch submit /sweeps/x.yaml
#
# Discovery is unicast (container networks carry no multicast): workers and clients list
# the coordinator's service name as their peer; the entrypoint writes the Cyclone config.


x-perch: &perch
  image: ${PERCH_IMAGE:-perch:latest}
  build:
    context: ../..
    dockerfile: deploy/docker/Dockerfile
  environment: &perch-env
    PERCH_DDS_DOMAIN: ${PERCH_DDS_DOMAIN:-0}
    PERCH_INTERFACE: ${PERCH_INTERFACE:-auto}
    PERCH_PEERS: coordinator
    PERCH_WAIT_FOR_PEERS: "60"
    PERCH_LOG_JSON: "1"

services:
  coordinator:
    <<: *perch
    hostname: coordinator
    environment:
      <<: *perch-env
      PERCH_ROLE: coordinator
      PERCH_PEERS: ""
      PERCH_WAIT_FOR_PEERS: "0"
      PERCH_DB: /var/lib/perch/perch.sqlite
      PERCH_METRICS_PORT: "9464"
      PERCH_METRICS_ADDRESS: 0.0.0.0
      # The REST API and dashboard; its token is /var/lib/perch/perch.sqlite.api-token on
      # the volume (`docker compose exec coordinator cat ...`). It listens on the
      # container's interface because the host reaches a container only through it; the
      # port is published on the host's 127.0.0.1 alone, as the metrics are.
      PERCH_API_PORT: "8765"
      PERCH_API_ADDRESS: 0.0.0.0
    volumes:
      - perch-db:/var/lib/perch
    ports:
      # Metrics, health, the API and dashboard for the host only (http://127.0.0.1:8765/);
      # DDS stays on the compose network.
      - "127.0.0.1:${PERCH_METRICS_HOST_PORT:-9464}:9464"
      - "127.0.0.1:${PERCH_API_HOST_PORT:-8765}:8765"
    # SIGTERM lets the coordinator finish its step and close the database cleanly.
    stop_grace_period: 10s
    restart: unless-stopped

  worker:
    <<: *perch
    environment:
      <<: *perch-env
      PERCH_ROLE: worker
      PERCH_THREADS: ${PERCH_WORKER_THREADS:-2}
    depends_on:
      - coordinator
    deploy:
      replicas: ${PERCH_WORKERS:-2}
    restart: unless-stopped

  # `docker compose run --rm client perch submit|status|watch|envelope ...`; mount sweeps
  # and outputs from the host directory ./sweeps.
  client:
    <<: *perch
    profiles: [client]
    environment:
      <<: *perch-env
    volumes:
      - ${PERCH_SWEEPS:-./sweeps}:/sweeps
    command: ["perch", "status"]
    restart: "no"

volumes:
  perch-db:
