- targets: ["citf-1:8000", "citf-2:8000"]
  labels:
    service: citf
