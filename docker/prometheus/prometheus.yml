# Scrapes every citf replica's /metrics. The replicas are listed in targets/*.yml (file
# service discovery, re-read on change), so scaling edits that file, not this one;
# tests/ops uses this same file with its own targets file and a shorter interval.
global:
  scrape_interval: 5s
  evaluation_interval: 5s

scrape_configs:
  - job_name: citf
    metrics_path: /metrics
    file_sd_configs:
      - files:
          - targets/*.yml
    relabel_configs:
      # "citf-1:8000" -> replica="citf-1", the name the replica reports in X-Replica.
      - source_labels: [__address__]
        regex: "([^:]+):\\d+"
        target_label: replica
  - job_name: prometheus
    static_configs:
      - targets: ["localhost:9090"]
