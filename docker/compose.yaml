# Two citf replicas behind nginx (session-affine), Prometheus and Grafana.
#   docker compose -f docker/compose.yaml up --build     (see docs/deploy.md)
# Service: http://localhost:8080   Prometheus: http://localhost:9090   Grafana: http://localhost:3000
name: citf

x-citf: &citf
  build:
    context: ..
    dockerfile: docker/Dockerfile
  image: citf:0.1.0
  restart: unless-stopped
  environment: &citf-env
    CITF_TORCH_THREADS: "1"
    CITF_LOG_LEVEL: info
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
    image: nginx:1.27.3-alpine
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
    image: prom/prometheus:v2.55.1
    command:
      - --config.file=/etc/prometheus/prometheus.yml
      - --storage.tsdb.path=/prometheus
      - --storage.tsdb.retention.time=7d
    volumes:
      - ./prometheus:/etc/prometheus:ro
      - prometheus-data:/prometheus
    ports: ["9090:9090"]
    restart: unless-stopped

  grafana:
    image: grafana/grafana:11.4.0
    environment:
      GF_AUTH_ANONYMOUS_ENABLED: "true"
      GF_AUTH_ANONYMOUS_ORG_ROLE: Viewer
      GF_DASHBOARDS_DEFAULT_HOME_DASHBOARD_PATH: /var/lib/grafana/dashboards/citf.json
    volumes:
      - ./grafana/provisioning:/etc/grafana/provisioning:ro
      - ./grafana/dashboards:/var/lib/grafana/dashboards:ro
      - grafana-data:/var/lib/grafana
    ports: ["3000:3000"]
    depends_on: [prometheus]
    restart: unless-stopped

volumes:
  prometheus-data:
  grafana-data:
