format: aldmp-library/1
entries:
  - {primitive: p.yaml, query: [0.1]}
  - {primitive: p.yaml, query: [0.1]}
