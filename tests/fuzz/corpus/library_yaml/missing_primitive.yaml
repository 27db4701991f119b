format: aldmp-library/1
entries:
  - {primitive: missing.yaml, query: [1]}
