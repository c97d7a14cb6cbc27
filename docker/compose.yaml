# Two citf replicas behind nginx (session-affine), Prometheus and Grafana.
#   GRAFANA_ADMIN_PASSWORD=... docker compose -f docker/compose.yaml up --build  (docs/deploy.md)
# Service: http://HOST:8080 (nginx, the only port on every interface)
# Prometheus: http://127.0.0.1:9090   Grafana: http://127.0.0.1:3000 (this host only)
# Images are pinned by tag and index digest (the digest is what is pulled).
name: citf

x-citf: &citf
  build:
    context: ..
    dockerfile: docker/Dockerfile
  image: citf:0.1.0
  restart: unless-stopped
  environment: &citf-env
    CITF_TORCH_THREADS: "1"
    # two replicas on one host, a core each: one part per forward (docs/performance.md,
    # Service: replicas and parts)
    CITF_INFERENCE_PARTS: "1"
    CITF_LOG_LEVEL: info
    # API keys (hashes only; docs/service.md, Security model): the directory is mounted,
    # not the file, so that a key file replaced on the host is seen without a restart
    CITF_API_KEYS_FILE: /etc/citf/keys/keys.json
    CITF_REQUIRE_KEYS: "true"
  volumes:
    - ./keys:/etc/citf/keys:ro
  expose: ["8000"]

services:
  citf-1:
    <<: *citf
    environment:
      <<: *citf-env
      CITF_REPLICA_NAME: citf-1
  citf-2:
    <<: *citf
    environment:
      <<: *citf-env
      CITF_REPLICA_NAME: citf-2

  nginx:
    image: nginx:1.27.3-alpine@sha256:814a8e88df978ade80e584cc5b333144b9372a8e3c98872d07137dbf3b44d0e4
    environment:
      NGINX_PORT: "8080"
    volumes:
      - ./nginx/templates:/etc/nginx/templates:ro
      - ./nginx/citf:/etc/nginx/citf:ro
    ports: ["8080:8080"]
    depends_on:
      citf-1: {condition: service_healthy}
      citf-2: {condition: service_healthy}
    restart: unless-stopped

  prometheus:
    image: prom/prometheus:v2.55.1@sha256:2659f4c2ebb718e7695cb9b25ffa7d6be64db013daba13e05c875451cf51b0d3
    command:
      - --config.file=/etc/prometheus/prometheus.yml
      - --storage.tsdb.path=/prometheus
      - --storage.tsdb.retention.time=7d
    volumes:
      - ./prometheus:/etc/prometheus:ro
      - prometheus-data:/prometheus
    # No authentication of its own: loopback only (an SSH tunnel or a reverse proxy with
    # authentication to reach it from elsewhere).
    ports: ["127.0.0.1:9090:9090"]
    restart: unless-stopped

  grafana:
    image: grafana/grafana:11.4.0@sha256:d8ea37798ccc41061a62ab080f2676dda6bf7815558499f901bdb0f533a456fb
    environment:
      # Logins only: no anonymous viewers, no sign-up. compose refuses to start without
      # the admin password, taken from the environment (never from a file in git).
      GF_AUTH_ANONYMOUS_ENABLED: "false"
      GF_USERS_ALLOW_SIGN_UP: "false"
      GF_SECURITY_ADMIN_USER: ${GRAFANA_ADMIN_USER:-admin}
      GF_SECURITY_ADMIN_PASSWORD: ${GRAFANA_ADMIN_PASSWORD:?set GRAFANA_ADMIN_PASSWORD (docs/deploy.md)}
      GF_DASHBOARDS_DEFAULT_HOME_DASHBOARD_PATH: /var/lib/grafana/dashboards/citf.json
    volumes:
      - ./grafana/provisioning:/etc/grafana/provisioning:ro
      - ./grafana/dashboards:/var/lib/grafana/dashboards:ro
      - grafana-data:/var/lib/grafana
    ports: ["127.0.0.1:3000:3000"]
    depends_on: [prometheus]
    restart: unless-stopped

volumes:
  prometheus-data:
  grafana-data:
